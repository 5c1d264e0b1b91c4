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

#include <fstream>

#include "spa/core/fs.h"
#include "spa/io/mesh_io.h"
#include "test_util.h"

TEST(Cli, PoseAndModelInfoOnTheSyntheticModel) {
  spa::test::TempDir dir;
  const std::string model = (dir / "m.npz").string();
  ASSERT_EQ(run_cli({"make-body-model", "--out", model, "--vertices", "3000", "--quiet"}), 0);
  EXPECT_EQ(run_cli({"model-info", model}), 0);
  const std::string params = (dir / "p.json").string();
  std::vector<double> body(63, 0.0);
  body[3 * 17 + 1] = -0.8;  // left elbow (joint 18)
  std::string json = "{\"body_pose\": [";
  for (size_t i = 0; i < body.size(); ++i) json += (i ? "," : "") + std::to_string(body[i]);
  json += "], \"transl\": [0, 1, 0]}";
  spa::write_text_atomic(params, json);
  const std::string out = (dir / "posed.ply").string();
  ASSERT_EQ(run_cli({"pose", "--model", model, "--params", params, "--out", out, "--color-parts"}), 0);
  const auto mesh = spa::io::read_mesh(out);
  EXPECT_GT(mesh.num_faces(), 1000);
  EXPECT_TRUE(mesh.has_colors());
  // transl moves the whole body up by exactly 1 m.
  spa::write_text_atomic(dir / "p0.json", "{\"body_pose\": [" + json.substr(json.find('[') + 1, json.find(']') - json.find('[') - 1) + "]}");
  ASSERT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "p0.json").string(), "--out", (dir / "p0.ply").string()}), 0);
  const auto mesh0 = spa::io::read_mesh(dir / "p0.ply");
  ASSERT_EQ(mesh0.num_vertices(), mesh.num_vertices());
  EXPECT_NEAR((mesh.vertices.col(1) - mesh0.vertices.col(1)).mean(), 1.0, 1e-4);
  EXPECT_NEAR((mesh.vertices.col(0) - mesh0.vertices.col(0)).cwiseAbs().maxCoeff(), 0.0, 1e-4);
  // NaN parameters and missing files are clear errors with exit code 1.
  spa::write_text_atomic(dir / "nan.json", "{\"transl\": [0, NaN, 0]}");
  EXPECT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "nan.json").string(), "--out", out}), 1);
  EXPECT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "none.json").string(), "--out", out}), 1);
  EXPECT_EQ(run_cli({"model-info", (dir / "none.npz").string()}), 1);
}
