#include <gtest/gtest.h>

#include "spa/cli/cli.h"

using spa::cli::run_cli;

TEST(Cli, HelpAndVersionSucceed) {
  EXPECT_EQ(run_cli({"--help"}), 0);
  EXPECT_EQ(run_cli({"--version"}), 0);
}

TEST(Cli, UnknownVerbIsUsageError) { EXPECT_EQ(run_cli({"frobnicate"}), 2); }

TEST(Cli, NoArgumentsIsUsageError) { EXPECT_EQ(run_cli({}), 2); }

TEST(Cli, BenchUnknownSuiteIsUsageError) { EXPECT_EQ(run_cli({"bench", "nope"}), 2); }
