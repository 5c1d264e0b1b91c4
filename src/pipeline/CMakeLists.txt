# The engines behind animate, compose, eval and export (docs/ARCHITECTURE.md "pipeline").
# NOT BUILT YET: animate.cpp, composite_avatar.cpp, evaluate.cpp, export_avatar.cpp and
# motion_source.cpp are written against the area contracts but wait for the trainer (avatar.cpp,
# pose_avatar.cpp) and the data loaders (xhumans.cpp, amass.cpp) to be built; the verbs that use
# them are in apps/cli/pending/, the bench suites in bench/pending/ (issues #6, #8).
target_sources(spa_core PRIVATE
)
