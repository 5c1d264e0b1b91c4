# Sources of the 'train' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
