# Sources of the 'mesh' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
