// A second body model that differs from spa's generator the way real SMPL-X files differ
// (issue 16): made by numpy from the default model (make_foreign_model.py: remeshed by centroid
// splits, re-skinned by interpolation, vertex and face order shuffled, v1.0 layout with 10 + 10
// components, float64, extra keys such as vt / ft / part2num). spa must pose it like the original
// and run make-subject, train and eval on it.
#include <gtest/gtest.h>

#include <cmath>

#include "spa/body/smplx_model.h"
#include "spa/cli/cli.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/io/npy.h"
#include "test_util.h"

using namespace spa;
using spa::cli::run_cli;

namespace {

const char* kRunScript = "import runpy, sys\nsys.argv = sys.argv[1:]\nrunpy.run_path(sys.argv[0], run_name='__main__')\n";

std::string foreign_script() { return std::string(SPA_TEST_DIR) + "/pipeline/make_foreign_model.py"; }

}  // namespace

TEST(ForeignModel, PosesLikeTheModelItWasMadeFromAndTrainsAndEvaluates) {
  SPA_REQUIRE_NUMPY();
  test::TempDir dir("spa_foreign_model");
  const std::string base = (dir / "base.npz").string(), foreign = (dir / "foreign.npz").string(),
                    map = (dir / "map.npy").string();
  ASSERT_EQ(run_cli({"make-body-model", "--out", base, "--seed", "0", "--quiet"}), 0);
  std::string out;
  ASSERT_EQ(test::run_python(kRunScript, {foreign_script(), base, foreign, map, "12500"}, &out), 0) << out;

  const body::SmplxModel a = body::SmplxModel::load(base), b = body::SmplxModel::load(foreign);
  EXPECT_GE(b.num_vertices(), 10500);
  EXPECT_LE(b.num_vertices(), 14000);
  EXPECT_GT(b.num_faces(), a.num_faces());
  EXPECT_EQ(b.num_betas(), 10);
  EXPECT_EQ(b.num_expression(), 10);

  // The same parameters (10 betas, 10 expressions; zero beyond in the original) pose the same
  // surface: every original vertex sits where the foreign model puts its copy.
  torch::manual_seed(3);
  body::SmplxParams pb = body::SmplxParams::zeros(2, 10, 10);
  pb.betas = torch::randn({2, 10}) * 0.8;
  pb.expression = torch::randn({2, 10}) * 0.5;
  pb.global_orient = torch::randn({2, 3}) * 0.4;
  pb.body_pose = torch::randn({2, 63}) * 0.3;
  pb.left_hand_pose = torch::randn({2, 45}) * 0.3;
  pb.right_hand_pose = torch::randn({2, 45}) * 0.3;
  pb.jaw_pose = torch::randn({2, 3}) * 0.2;
  pb.transl = torch::randn({2, 3});
  body::SmplxParams pa = pb;
  pa.betas = torch::cat({pb.betas, torch::zeros({2, a.num_betas() - 10})}, 1);
  pa.expression = torch::cat({pb.expression, torch::zeros({2, a.num_expression() - 10})}, 1);
  {
    torch::NoGradGuard ng;  // scoped: training below needs autograd on this thread
    const torch::Tensor va = a.forward(pa).vertices, vb = b.forward(pb).vertices;
    const std::vector<int64_t> idx = io::read_npy(map).to_vector<int64_t>();
    ASSERT_EQ(static_cast<int64_t>(idx.size()), a.num_vertices());
    const torch::Tensor picked = vb.index_select(1, torch::tensor(idx, torch::kInt64));
    EXPECT_LT((picked - va).abs().max().item<double>(), 2e-5);
  }

  // The whole pipeline on the foreign model.
  const std::string subj = (dir / "subj").string(), av = (dir / "av").string(), ev = (dir / "eval").string();
  ASSERT_EQ(run_cli({"make-subject", "--model", foreign, "--out", subj, "--preset", "clothed", "--seed", "4",
                     "--train-takes", "1", "--test-takes", "1", "--frames", "3", "--test-frames", "1", "--faces", "8000",
                     "--quiet"}),
            0);
  ASSERT_EQ(run_cli({"train", "--model", foreign, "--subject", subj, "--out", av, "--preset", "tiny", "--quiet"}), 0);
  ASSERT_EQ(run_cli({"eval", "--avatar", av, "--subject", subj, "--model", foreign, "--out", ev, "--samples", "2000",
                     "--iou-grid", "32", "--quiet"}),
            0);
  const Json m = read_json_file(fs::path(ev) / "metrics.json");
  int avatar_rows = 0;
  for (const Json& r : m.at("rows")) {
    const double cd = r.at("cd_mm").get<double>();
    EXPECT_TRUE(std::isfinite(cd)) << r.dump();
    if (r.at("method") == "avatar" && r.at("region") == "all") {
      ++avatar_rows;
      EXPECT_LT(cd, 60.0) << "the tiny avatar should at least cover the scan: " << r.dump();
    }
  }
  EXPECT_EQ(avatar_rows, 1);
}
