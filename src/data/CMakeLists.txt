# Sources of the 'data' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
