# The libFuzzer targets (fuzz/, a separate clang configuration) build and run a few thousand
# inputs each over their seeds, so a broken fuzz build fails the test command. Needs clang++ and
# libFuzzer (scripts/setup.sh --tests); fails, not skips, without them. About 2 minutes on 2 cores
# the first time (the build), under a minute after.
add_test(NAME Fuzz.BuildAndRun
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/build-fuzz)
set_tests_properties(Fuzz.BuildAndRun PROPERTIES TIMEOUT 1200)
