# Sources of the 'io' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
