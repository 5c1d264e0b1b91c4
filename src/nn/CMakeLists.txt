# Sources of the 'nn' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
