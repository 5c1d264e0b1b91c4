# Sources of the 'body' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
