# Sources of the 'avatar' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
