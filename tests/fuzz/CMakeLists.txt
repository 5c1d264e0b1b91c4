# The libFuzzer targets (fuzz/, a separate clang configuration) build and run a few thousand
# inputs each over their seeds, so a broken fuzz build fails the test command. Needs clang++ and
# libFuzzer (scripts/setup.sh --tests); fails, not skips, without them. About a minute on 2 cores.
add_test(NAME Fuzz.BuildAndRun
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/build-fuzz)
set_tests_properties(Fuzz.BuildAndRun PROPERTIES TIMEOUT 1200)
