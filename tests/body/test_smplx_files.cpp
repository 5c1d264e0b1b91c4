// Model files written by real producers (numpy, Python pickle with scipy sparse) load to the same
// model; broken files give errors naming the file.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "body_test_model.h"
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/core/error.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxModel;

void write_model_npz(const fs::path& path, const body::SmplxArrays& arrays) {
  io::NpzMap map;
  for (const auto& [k, t] : arrays) map[k] = io::tensor_to_npy(t);
  io::write_npz(path, map);
}

float max_diff(const SmplxModel& a, const SmplxModel& b) {
  auto p = random_params(2, 10, 10, 0.5, 31);
  return (a.forward(p).vertices - b.forward(p).vertices).abs().max().item<float>();
}

TEST(SmplxFiles, NumpyVariantsLoad) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("spa_body_files");
  write_model_npz(dir / "model.npz", make_test_model().arrays);
  // As some releases store them: float32 arrays, uint32 faces and kintree (root 0xFFFFFFFF), an
  // object array (joint2num) that must be skipped, savez (STORED) instead of compressed.
  const char* script = R"(
import sys, numpy as np
m = dict(np.load(sys.argv[1]))
out = {}
for k, v in m.items():
    out[k] = v.astype(np.float32) if v.dtype.kind == 'f' else v.astype(np.uint32)
out['kintree_table'][0, 0] = 0xFFFFFFFF
out['joint2num'] = np.array({'pelvis': 0}, dtype=object)
np.savez(sys.argv[2], **out)
)";
  std::string out;
  ASSERT_EQ(run_python(script, {(dir / "model.npz").string(), (dir / "variant.npz").string()}, &out), 0) << out;
  const auto a = SmplxModel::load(dir / "model.npz");
  const auto b = SmplxModel::load(dir / "variant.npz");
  EXPECT_EQ(b.parents()[0], -1);
  EXPECT_LT(max_diff(a, b), 1e-5);
}

TEST(SmplxFiles, PickleWithSparseRegressorLoads) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("spa_body_files");
  write_model_npz(dir / "model.npz", make_test_model().arrays);
  const char* script = R"(
import sys, pickle, numpy as np
try:
    import scipy.sparse as sp
except ImportError:
    sp = None
m = dict(np.load(sys.argv[1]))
if sp is not None:
    m['J_regressor'] = sp.csc_matrix(m['J_regressor'])
m['bs_style'] = 'lbs'
m['bs_type'] = 'lrotmin'
with open(sys.argv[2], 'wb') as f:
    pickle.dump(m, f, protocol=2)
)";
  std::string out;
  ASSERT_EQ(run_python(script, {(dir / "model.npz").string(), (dir / "model.pkl").string()}, &out), 0) << out;
  const auto a = SmplxModel::load(dir / "model.npz");
  const auto b = SmplxModel::load(dir / "model.pkl");
  EXPECT_EQ(b.num_vertices(), a.num_vertices());
  EXPECT_LT(max_diff(a, b), 1e-5);
}

TEST(SmplxFiles, BrokenFilesNameTheFile) {
  TempDir dir("spa_body_files");
  write_model_npz(dir / "model.npz", make_test_model().arrays);
  auto bytes = read_file_bytes(dir / "model.npz");
  bytes.resize(bytes.size() / 2);
  write_bytes_atomic(dir / "truncated.npz", bytes.data(), bytes.size());
  for (const char* name : {"truncated.npz", "missing.npz", "model.obj"}) {
    try {
      SmplxModel::load(dir / name);
      ADD_FAILURE() << name << " loaded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  // A model file without the regressor names the key and the file.
  auto arrays = make_test_model().arrays;
  arrays.erase("J_regressor");
  write_model_npz(dir / "noreg.npz", arrays);
  try {
    SmplxModel::load(dir / "noreg.npz");
    ADD_FAILURE() << "loaded without J_regressor";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("noreg.npz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("J_regressor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spa::test
