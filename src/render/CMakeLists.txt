# Sources of the 'render' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
