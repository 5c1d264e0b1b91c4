#include <cstring>
#include <gtest/gtest.h>

#include <cmath>

#include "data/data_fixtures.h"
#include "spa/body/params_io.h"
#include "spa/core/error.h"
#include "spa/data/regions.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/data/xhumans.h"
#include "spa/io/npy.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"
#include "spa/geometry/knn.h"

namespace spa::data {
namespace {

using test::tiny_model;
using test::tiny_subject;
using geometry::sample_surface;
using geometry::SurfaceSamples;
using namespace spa::synth;  // the generator under test

MatX3f posed_body(const body::SmplxParams& p) {
  torch::NoGradGuard ng;
  const torch::Tensor v = tiny_model().forward(p).vertices[0].contiguous();
  MatX3f m(v.size(0), 3);
  std::memcpy(m.data(), v.data_ptr<float>(), sizeof(float) * static_cast<size_t>(v.numel()));
  return m;
}

// Distance from each point to the posed body surface, approximated by dense surface samples.
std::vector<float> distances_to_body(const MatX3f& points, const MatX3f& body_vertices) {
  Mesh body;
  body.vertices = body_vertices;
  const torch::Tensor f = tiny_model().faces().to(torch::kInt).contiguous();
  body.faces = Eigen::Map<const MatX3i>(f.data_ptr<int32_t>(), f.size(0), 3);
  const SurfaceSamples s = sample_surface(body, 1000000, 1);
  geometry::KdTree tree(s.points);
  std::vector<float> d(static_cast<size_t>(points.rows()));
  for (int64_t i = 0; i < points.rows(); ++i) {
    float d2 = 0;
    tree.nearest(points.row(i).data(), &d2);
    d[static_cast<size_t>(i)] = std::sqrt(d2);
  }
  return d;
}

float median(std::vector<float> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(Subject, LayoutRoundTripAndFitsMatchTheirPly) {
  const fs::path root = tiny_subject("clothed");
  for (const char* f : {"gender.txt", "mean_shape_smplx.npy", "gt/canonical_scan.ply", "gt/README.txt", "subject.json",
                        "train/Take1/meshes_pkl/mesh-f00001.pkl", "train/Take1/meshes_pkl/atlas-f00001.pkl",
                        "train/Take1/meshes_ply/mesh-f00002.ply", "train/Take1/meshes_obj/mesh-f00001.obj",
                        "train/Take1/SMPLX/mesh-f00002_smplx.pkl", "train/Take1/SMPLX/mesh-f00002_smplx.ply",
                        "test/Take1/SMPLX/mesh-f00001_smplx.pkl"})
    EXPECT_TRUE(fs::is_regular_file(root / f)) << f;
  const XHumansSubject s = open_xhumans(root);
  EXPECT_EQ(s.gender, "neutral");
  EXPECT_EQ(s.mean_betas.size(), static_cast<size_t>(tiny_model().num_betas()));
  ASSERT_EQ(s.train.size(), 2u);
  ASSERT_EQ(s.test.size(), 1u);
  EXPECT_EQ(s.mesh_format, "pkl");
  EXPECT_EQ(s.train[1].frame_id, "00002");
  for (const FrameRef& r : s.train) {
    const ScanFrame fr = load_frame(r, tiny_model());
    ASSERT_GT(fr.scan.num_faces(), 10000);
    EXPECT_FALSE(fr.scan.texture.empty());
    EXPECT_TRUE(fr.scan.has_uvs());
    // The fit's betas are the subject's mean shape, and its ply is the body posed by the fit.
    for (size_t i = 0; i < s.mean_betas.size(); ++i)
      EXPECT_NEAR(fr.params.betas[0][static_cast<int64_t>(i)].item<float>(), s.mean_betas[i], 1e-6);
    const Mesh fit_ply = io::read_ply(r.params.parent_path() / ("mesh-f" + r.frame_id + "_smplx.ply"));
    const MatX3f body = posed_body(fr.params);
    ASSERT_EQ(fit_ply.num_vertices(), body.rows());
    EXPECT_LT((fit_ply.vertices - body).cwiseAbs().maxCoeff(), 1e-5f);
  }
  // The same frame in the three formats: the same surface, the same colours.
  const ScanFrame a = load_frame(open_xhumans(root, {"pkl"}).train[0], tiny_model());
  const ScanFrame b = load_frame(open_xhumans(root, {"ply"}).train[0], tiny_model());
  const ScanFrame c = load_frame(open_xhumans(root, {"obj"}).train[0], tiny_model());
  ASSERT_EQ(a.scan.num_faces(), b.scan.num_faces());
  ASSERT_EQ(c.scan.num_faces(), b.scan.num_faces());
  const SurfaceSamples sa = sample_surface(a.scan, 4000, 2), sb = sample_surface(b.scan, 4000, 2),
                       sc = sample_surface(c.scan, 4000, 2);
  EXPECT_LT((sa.points - sb.points).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_LT((sc.points - sb.points).cwiseAbs().maxCoeff(), 1e-4f);
  ASSERT_EQ(sa.colors.rows(), 4000);
  ASSERT_EQ(sc.colors.rows(), 4000);
  // Texture (exact pattern) vs interpolated vertex colours (blurred): close on average.
  EXPECT_LT((sa.colors - sb.colors).cwiseAbs().mean(), 0.08f);
  EXPECT_LT((sc.colors - sa.colors).cwiseAbs().mean(), 0.03f);  // JPEG vs exact atlas
}

TEST(Subject, ClothedHasGarmentsAwayFromTheBodyAndBareSkinOnIt) {
  const fs::path root = tiny_subject("clothed");
  const Mesh canon = io::read_ply(root / "gt/canonical_scan.ply");
  ASSERT_TRUE(canon.vertex_properties.count("material"));
  const VecXf& material = canon.vertex_properties.at("material");
  ASSERT_TRUE(canon.has_labels());
  const XHumansSubject s = open_xhumans(root, {"ply"});
  const ScanFrame fr = load_frame(s.train[1], tiny_model());
  ASSERT_EQ(fr.scan.num_vertices(), canon.num_vertices());  // no holes: vertex order is the canonical one
  const std::vector<float> d = distances_to_body(fr.scan.vertices, posed_body(fr.params));
  std::vector<float> garment, hands;
  for (int64_t v = 0; v < canon.num_vertices(); ++v) {
    const int m = static_cast<int>(material[v]);
    if (m == 1 || m == 2) garment.push_back(d[static_cast<size_t>(v)]);
    if (canon.labels[v] == 4 || canon.labels[v] == 5) hands.push_back(d[static_cast<size_t>(v)]);
  }
  ASSERT_GT(garment.size(), 1000u);
  ASSERT_GT(hands.size(), 50u);
  EXPECT_GT(median(garment), 0.006f) << "garments should stand off the body";
  EXPECT_LT(median(hands), 0.0015f) << "bare hands should lie on the body";
  // Region labels of the scan vertices: hands are hands.
  const VecXi regions = region_labels(fr.scan.vertices, posed_body(fr.params), smplx_vertex_regions(tiny_model()));
  int64_t hand_ok = 0, hand_n = 0;
  for (int64_t v = 0; v < canon.num_vertices(); ++v)
    if (canon.labels[v] == 4) hand_n++, hand_ok += regions[v] == LeftHand;
  EXPECT_GT(hand_ok, hand_n * 9 / 10);
}

// fold_scale 0: the same subject without its pose-dependent folds. Bare skin is the posed body in
// both; the garments move by at most the folds' largest amplitude (6 mm) and, in a posed frame,
// by more than scanner-noise size somewhere.
TEST(Subject, FoldScaleZeroRemovesOnlyTheGarmentsPoseDependentFolds) {
  spa::test::TempDir dir("spa_subject_folds");
  synth::SubjectOptions o = test::tiny_subject_options("clothed");
  o.formats = "ply";
  o.test_takes = 0;
  o.fold_scale = 0;
  synth::make_subject(tiny_model(), "synthetic(3000)", dir.path() / "flat", o);
  const fs::path folded = tiny_subject("clothed");
  const Mesh canon = io::read_ply(folded / "gt/canonical_scan.ply");
  const VecXf& material = canon.vertex_properties.at("material");
  for (int f = 0; f < o.frames; ++f) {
    const std::string name = fmt::format("meshes_ply/mesh-f{:05d}.ply", f + 1);
    const Mesh a = io::read_ply(folded / "train/Take1" / name), b = io::read_ply(dir.path() / "flat/train/Take1" / name);
    ASSERT_EQ(a.num_vertices(), b.num_vertices());
    float skin = 0, garment = 0;
    for (int64_t v = 0; v < a.num_vertices(); ++v) {
      const float d = (a.vertices.row(v) - b.vertices.row(v)).norm();
      if (material[v] == 0) skin = std::max(skin, d);
      if (material[v] == 1 || material[v] == 2) garment = std::max(garment, d);
    }
    EXPECT_LT(skin, 1e-6f) << name;
    EXPECT_LT(garment, 0.0061f) << name;
    EXPECT_GT(garment, 0.0005f) << name << ": the folded subject should have folds";
  }
  o.fold_scale = -1;
  EXPECT_THROW(synth::make_subject(tiny_model(), "synthetic(3000)", dir.path() / "bad", o), Error);
}

TEST(Subject, LooseAndMinimalPresets) {
  {
    const fs::path root = tiny_subject("clothed-loose");
    const Mesh canon = io::read_ply(root / "gt/canonical_scan.ply");
    const VecXf& material = canon.vertex_properties.at("material");
    int skirt = 0, hair = 0;
    for (int64_t v = 0; v < canon.num_vertices(); ++v) skirt += material[v] == 3, hair += material[v] == 4;
    EXPECT_GT(skirt, 1000);
    EXPECT_GT(hair, 50);
  }
  const fs::path root = tiny_subject("minimal");
  EXPECT_TRUE(fs::is_regular_file(root / "amass/train/Take1_stageii.npz"));
  const XHumansSubject s = open_xhumans(root);
  const ScanFrame fr = load_frame(s.train[0], tiny_model());
  // The minimal scan is the posed body itself.
  const MatX3f body = posed_body(fr.params);
  ASSERT_EQ(fr.scan.num_vertices() , static_cast<int64_t>(fr.scan.num_faces()) * 3);  // pkl: split per corner
  const std::vector<float> d = distances_to_body(fr.scan.vertices, body);
  EXPECT_LT(median(d), 0.001f);
  EXPECT_LT(*std::max_element(d.begin(), d.end()), 0.006f);
}

TEST(Subject, PythonReadsOurPickles) {
  SPA_REQUIRE_NUMPY();
  const fs::path take = tiny_subject("clothed") / "train/Take1";
  std::string out;
  const int rc = spa::test::run_python(
      "import pickle, sys, numpy as np\n"
      "m = pickle.load(open(sys.argv[1], 'rb'))\n"
      "a = pickle.load(open(sys.argv[2], 'rb'))\n"
      "p = pickle.load(open(sys.argv[3], 'rb'))\n"
      "assert set(m) == {'vertices', 'normals', 'uvs', 'faces'}, m.keys()\n"
      "assert m['vertices'].shape[1] == 3 and m['uvs'].shape[1] == 2 and m['faces'].max() < len(m['vertices'])\n"
      "assert a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3\n"
      "assert np.asarray(p['body_pose']).size == 63 and np.asarray(p['left_hand_pose']).size == 45\n"
      "print(len(m['faces']), a.shape[0], np.asarray(p['transl']).ravel()[1])\n",
      {(take / "meshes_pkl/mesh-f00001.pkl").string(), (take / "meshes_pkl/atlas-f00001.pkl").string(),
       (take / "SMPLX/mesh-f00001_smplx.pkl").string()},
      &out);
  EXPECT_EQ(rc, 0) << out;
}

// Bad data: copies the clothed subject and breaks one thing at a time.
class BadSubject : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = dir_.path() / "s";
    fs::copy(tiny_subject("clothed"), root_, fs::copy_options::recursive);
  }
  std::string error_of(const std::function<void()>& fn) {
    try {
      fn();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  spa::test::TempDir dir_{"spa_bad_subject"};
  fs::path root_;
};

TEST_F(BadSubject, MissingFiles) {
  fs::remove(root_ / "train/Take1/SMPLX/mesh-f00002_smplx.pkl");
  std::string e = error_of([&] { open_xhumans(root_); });
  EXPECT_NE(e.find("mesh-f00002_smplx.pkl"), std::string::npos) << e;
  EXPECT_NE(e.find("no SMPL-X partner"), std::string::npos) << e;
  fs::remove(root_ / "mean_shape_smplx.npy");
  e = error_of([&] { open_xhumans(root_); });
  EXPECT_NE(e.find("mean_shape_smplx.npy"), std::string::npos) << e;
}

TEST_F(BadSubject, MismatchedFrameIdsAndMissingAtlas) {
  const fs::path d = root_ / "train/Take1/meshes_ply";
  fs::rename(d / "mesh-f00002.ply", d / "mesh-f00007.ply");
  std::string e = error_of([&] { open_xhumans(root_, {"ply"}); });
  EXPECT_NE(e.find("mesh-f00007.ply"), std::string::npos) << e;
  fs::remove(root_ / "train/Take1/meshes_pkl/atlas-f00001.pkl");
  e = error_of([&] { open_xhumans(root_, {"pkl"}); });
  EXPECT_NE(e.find("atlas-f00001.pkl"), std::string::npos) << e;
}

TEST_F(BadSubject, WrongShapesEmptyMeshNaN) {
  const fs::path pkl = root_ / "train/Take1/meshes_pkl/mesh-f00001.pkl";
  const fs::path atlas = root_ / "train/Take1/meshes_pkl/atlas-f00001.pkl";
  auto write_mesh = [&](const std::vector<float>& v, int64_t rows, int64_t cols) {
    io::PyValue d = io::PyValue::make_dict();
    d.set("vertices", io::PyValue(io::make_npy<float>({rows, cols}, v.data())));
    const std::vector<int32_t> f = {0, 1, 2};
    d.set("faces", io::PyValue(io::make_npy<int32_t>({1, 3}, f.data())));
    io::write_pickle(pkl, d);
  };
  write_mesh({0, 0, 0, 1, 0, 0}, 3, 2);
  std::string e = error_of([&] { read_xhumans_pkl_mesh(pkl, atlas); });
  EXPECT_NE(e.find("'vertices' has shape (3, 2)"), std::string::npos) << e;
  write_mesh({}, 0, 3);
  e = error_of([&] { read_xhumans_pkl_mesh(pkl, atlas); });
  EXPECT_NE(e.find("empty mesh"), std::string::npos) << e;
  write_mesh({0, 0, 0, 1, 0, 0, 0, std::nanf(""), 0}, 3, 3);
  e = error_of([&] { read_xhumans_pkl_mesh(pkl, atlas); });
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
  // A fit with a wrong key shape.
  const fs::path fit = root_ / "train/Take1/SMPLX/mesh-f00001_smplx.pkl";
  io::PyValue p = io::read_pickle(fit);
  const std::vector<float> bad(60, 0.0f);
  p.set("body_pose", io::PyValue(io::make_npy<float>({1, 60}, bad.data())));
  io::write_pickle(fit, p);
  e = error_of([&] { load_frame(open_xhumans(root_, {"ply"}).train[0], tiny_model()); });
  EXPECT_NE(e.find("body_pose"), std::string::npos) << e;
}

}  // namespace
}  // namespace spa::data
