// Parameter files with the X-Humans keys: json / npz / pkl in both directions, defaults, errors.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "body_test_model.h"
#include "spa/body/params_io.h"
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/error.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxModel;
using body::SmplxParams;

const SmplxModel& model() {
  static const SmplxModel m = SmplxModel::from_arrays(make_test_model().arrays, "test-model");
  return m;
}

float max_diff(const SmplxParams& a, const SmplxParams& b) {
  float d = 0;
  auto fa = a.fields();
  auto fb = b.fields();
  for (size_t i = 0; i < fa.size(); ++i) {
    EXPECT_EQ(fa[i].second->sizes(), fb[i].second->sizes()) << fa[i].first;
    if (fa[i].second->sizes() == fb[i].second->sizes())
      d = std::max(d, (*fa[i].second - *fb[i].second).abs().max().item<float>());
  }
  return d;
}

void expect_error(const fs::path& path, const std::vector<std::string>& needles) {
  try {
    body::load_params(path, model());
    ADD_FAILURE() << path << " loaded";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path.filename().string()), std::string::npos) << msg;
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(ParamsIo, RoundTripsJsonNpzPkl) {
  TempDir dir("spa_params");
  const auto p = random_params(2, 10, 10, 0.5, 41);
  body::save_params_json(dir / "p.json", p);
  body::save_params_npz(dir / "p.npz", p);
  EXPECT_LT(max_diff(p, body::load_params(dir / "p.json", model())), 1e-6);
  EXPECT_LT(max_diff(p, body::load_params(dir / "p.npz", model())), 1e-7);
  body::save_params_pkl(dir / "p.pkl", p);
  EXPECT_LT(max_diff(p, body::load_params(dir / "p.pkl", model())), 1e-7);
}

TEST(ParamsIo, PythonReadsOurPickle) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("spa_params");
  auto p = random_params(1, 10, 10, 0.5, 42);
  body::save_params_pkl(dir / "p.pkl", p);
  const char* script = R"(
import sys, pickle, numpy as np
d = pickle.load(open(sys.argv[1], 'rb'))
want = {'global_orient': 3, 'transl': 3, 'body_pose': 63, 'left_hand_pose': 45, 'right_hand_pose': 45,
        'jaw_pose': 3, 'leye_pose': 3, 'reye_pose': 3, 'expression': 10, 'betas': 10}
for k, n in want.items():
    a = np.asarray(d[k])
    assert a.dtype == np.float32 and a.shape == (1, n), (k, a.dtype, a.shape)
print(repr(float(d['body_pose'][0, 5])))
)";
  std::string out;
  ASSERT_EQ(run_python(script, {(dir / "p.pkl").string()}, &out), 0) << out;
  EXPECT_NEAR(std::stod(out), p.body_pose[0][5].item<float>(), 1e-7);
}

TEST(ParamsIo, ReadsXHumansStylePickle) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("spa_params");
  // As X-Humans SMPLX/mesh-fNNNNN_smplx.pkl: a dict of numpy arrays, (N,) float64 and (1,N) float32.
  const char* script = R"(
import sys, pickle, numpy as np
d = {'global_orient': np.array([0.1, 0.2, 0.3]), 'transl': np.array([[0.0, 0.9, 0.1]], np.float32),
     'body_pose': np.linspace(-0.5, 0.5, 63), 'left_hand_pose': np.full((1, 45), 0.05, np.float32),
     'right_hand_pose': np.full(45, -0.05), 'jaw_pose': np.array([0.2, 0, 0]), 'leye_pose': np.zeros(3),
     'reye_pose': np.zeros((1, 3), np.float32), 'expression': np.arange(10) * 0.1,
     'betas': np.arange(10, dtype=np.float32)[None] * -0.1}
with open(sys.argv[1], 'wb') as f:
    pickle.dump(d, f, protocol=int(sys.argv[2]))
)";
  for (const char* proto : {"2", "4"}) {
    std::string out;
    ASSERT_EQ(run_python(script, {(dir / "x.pkl").string(), proto}, &out), 0) << out;
    const auto p = body::load_params(dir / "x.pkl", model());
    EXPECT_EQ(p.batch(), 1);
    EXPECT_NEAR(p.body_pose[0][62].item<float>(), 0.5f, 1e-6);
    EXPECT_NEAR(p.global_orient[0][2].item<float>(), 0.3f, 1e-6);
    EXPECT_NEAR(p.transl[0][1].item<float>(), 0.9f, 1e-6);
    EXPECT_NEAR(p.betas[0][9].item<float>(), -0.9f, 1e-6);
    EXPECT_NEAR(p.right_hand_pose[0][7].item<float>(), -0.05f, 1e-6);
    EXPECT_EQ(p.expression.size(1), 10);
  }
}

TEST(ParamsIo, MissingKeysDefaultToZero) {
  TempDir dir("spa_params");
  Json j;
  j["body_pose"] = std::vector<double>(63, 0.25);
  j["transl"] = std::vector<double>{1, 2, 3};
  j["unrelated"] = "ignored";
  write_json_file(dir / "p.json", j);
  const auto p = body::load_params(dir / "p.json", model());
  EXPECT_EQ(p.batch(), 1);
  EXPECT_EQ(p.betas.sizes(), (std::vector<int64_t>{1, 10}));
  EXPECT_EQ(p.left_hand_pose.sizes(), (std::vector<int64_t>{1, 45}));
  EXPECT_EQ(p.jaw_pose.abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(p.transl[0][2].item<float>(), 3.0f);
  model().forward(p);
}

TEST(ParamsIo, ErrorsNameFileAndKey) {
  TempDir dir("spa_params");
  Json j;
  j["body_pose"] = std::vector<double>(60, 0.0);
  write_json_file(dir / "short.json", j);
  expect_error(dir / "short.json", {"'body_pose'", "63"});
  // JSON has no NaN literal: NaN comes through npz and pkl.
  auto p = random_params(1, 10, 10, 0.1, 3);
  p.jaw_pose[0][1] = std::nanf("");
  body::save_params_npz(dir / "nan.npz", p);
  expect_error(dir / "nan.npz", {"'jaw_pose'", "non-finite"});
  body::save_params_pkl(dir / "nan.pkl", p);
  expect_error(dir / "nan.pkl", {"'jaw_pose'", "non-finite"});
  write_text_atomic(dir / "type.json", R"({"global_orient": "zero"})");
  expect_error(dir / "type.json", {"'global_orient'"});
  j = Json::object();
  j["global_orient"] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  j["transl"] = {{0.0, 0.0, 0.0}};
  write_json_file(dir / "batch.json", j);
  expect_error(dir / "batch.json", {"'transl'", "frames"});
  j = Json::object();
  j["betas"] = std::vector<double>(301, 0.0);
  write_json_file(dir / "betas.json", j);
  expect_error(dir / "betas.json", {"'betas'", "301"});
  write_text_atomic(dir / "p.yaml", "x");
  expect_error(dir / "p.yaml", {".yaml"});
}

}  // namespace
}  // namespace spa::test
