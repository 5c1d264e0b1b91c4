// Our forward pass against the independent numpy reference (smplx_reference.py), on a model and
// params written to files: vertices, joints, A and rest joints to 1e-5.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "body_test_model.h"
#include "spa/body/params_io.h"
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/core/error.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxForwardOptions;
using body::SmplxModel;

void write_model_npz(const fs::path& path, const body::SmplxArrays& arrays) {
  io::NpzMap map;
  for (const auto& [k, t] : arrays) map[k] = io::tensor_to_npy(t);
  io::write_npz(path, map);
}

Eigen::MatrixXd flat(const torch::Tensor& t) {
  auto c = t.detach().to(torch::kFloat64).contiguous().view({t.size(0), -1});
  Eigen::MatrixXd m(c.size(0), c.size(1));
  for (int64_t r = 0; r < c.size(0); ++r)
    for (int64_t k = 0; k < c.size(1); ++k) m(r, k) = c[r][k].item<double>();
  return m;
}

void compare_with_reference(const TestModelOptions& mo, const SmplxForwardOptions& opt, int hand_width,
                            uint64_t seed) {
  TempDir dir("spa_body_ref");
  const auto tm = make_test_model(mo);
  write_model_npz(dir / "model.npz", tm.arrays);
  const auto model = SmplxModel::load(dir / "model.npz");
  auto p = random_params(3, model.num_betas(), model.num_expression(), 0.5, seed, hand_width);
  body::save_params_npz(dir / "params.npz", p);
  const std::string script = read_file_text(fs::path(SPA_TEST_DIR) / "body" / "smplx_reference.py");
  std::string out;
  const int rc = run_python(script,
                            {"forward", (dir / "model.npz").string(), (dir / "params.npz").string(),
                             (dir / "ref.npz").string(), opt.pose_correctives ? "1" : "0",
                             opt.flat_hand_mean ? "1" : "0", std::to_string(opt.num_pca_comps)},
                            &out);
  ASSERT_EQ(rc, 0) << out;
  const auto ref = io::read_npz(dir / "ref.npz");
  const auto ours = model.forward(p, opt);
  EXPECT_TRUE(all_close(flat(ours.vertices), flat(io::npy_to_tensor(ref.at("vertices"))), 0, 1e-5)) << "vertices";
  EXPECT_TRUE(all_close(flat(ours.joints), flat(io::npy_to_tensor(ref.at("joints"))), 0, 1e-5)) << "joints";
  EXPECT_TRUE(all_close(flat(ours.A), flat(io::npy_to_tensor(ref.at("A"))), 0, 1e-5)) << "A";
  EXPECT_TRUE(all_close(flat(ours.rest_joints), flat(io::npy_to_tensor(ref.at("rest_joints"))), 0, 1e-5))
      << "rest_joints";
  // The comparison can fail: a different pose is far from the reference.
  auto q = p;
  q.body_pose = q.body_pose + 0.05;
  EXPECT_FALSE(all_close(flat(model.forward(q, opt).vertices), flat(io::npy_to_tensor(ref.at("vertices"))), 0, 1e-5));
}

TEST(SmplxReference, MatchesNumpyWithCorrectives) {
  SPA_REQUIRE_NUMPY();
  compare_with_reference({}, {}, 45, 21);
}

TEST(SmplxReference, MatchesNumpyWithoutCorrectives) {
  SPA_REQUIRE_NUMPY();
  SmplxForwardOptions opt;
  opt.pose_correctives = false;
  compare_with_reference({}, opt, 45, 22);
}

TEST(SmplxReference, MatchesNumpyPcaHandsFlatMean) {
  SPA_REQUIRE_NUMPY();
  SmplxForwardOptions opt;
  opt.num_pca_comps = 12;
  compare_with_reference({}, opt, 12, 23);
  opt.flat_hand_mean = true;
  compare_with_reference({}, opt, 12, 24);
}

TEST(SmplxReference, MatchesNumpyV10Layout) {
  SPA_REQUIRE_NUMPY();
  TestModelOptions mo;
  mo.components = 20;
  mo.uint32_root = true;
  compare_with_reference(mo, {}, 45, 25);
}

}  // namespace
}  // namespace spa::test
