# Sources of the 'losses' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
