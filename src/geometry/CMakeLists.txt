# Sources of the 'geometry' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
)
