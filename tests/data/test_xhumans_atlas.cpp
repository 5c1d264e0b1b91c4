// The X-Humans texture-atlas convention, tested against the rule itself (docs/DATA_CONVENTIONS.md),
// not against spa's writer: X-Avatar's data_process/preprocess_XHumans.py flips the pickled atlas
// top-bottom and then looks up (u, v) with trimesh's OpenGL rule (x = u (W-1), y = (1-v) (H-1)),
// so in the raw pickled array the colour of (u, v) sits at row v (H-1), column u (W-1). The JPEG of
// meshes_obj/ is written already flipped (standard OBJ convention).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numeric>

#include "data_fixtures.h"
#include "spa/data/atlas_convention.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/data/xhumans.h"
#include "spa/io/image_io.h"
#include "spa/io/npy.h"
#include "spa/io/obj.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"
#include "spa/geometry/knn.h"

namespace spa::data {
namespace {

using test::tiny_subject;

// A unit quad whose corners carry uv (0,0), (1,0), (0,1), (1,1), plus two inner / out-of-range uvs,
// and a raw atlas of four solid quadrants, written by Python's pickle and numpy. Raw array (row 0
// first): top-left red, top-right green, bottom-left blue, bottom-right white.
constexpr const char* kWriteQuad = R"(
import pickle, sys, numpy as np
n = int(sys.argv[3])
h = n // 2
atlas = np.zeros((n, n, 3), np.uint8)
atlas[:h, :h] = (255, 0, 0)
atlas[:h, h:] = (0, 255, 0)
atlas[h:, :h] = (0, 0, 255)
atlas[h:, h:] = (255, 255, 255)
uvs = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.2, 0.9], [-0.1, 1.2]], np.float32)
verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.2, 0.9, 0], [0.05, 0.95, 0]], np.float32)
faces = np.array([[0, 1, 2], [1, 3, 2], [2, 4, 5]], np.int64)
normals = np.tile(np.array([[0, 0, 1]], np.float32), (6, 1))
pickle.dump({'vertices': verts, 'normals': normals, 'uvs': uvs, 'faces': faces}, open(sys.argv[1], 'wb'))
pickle.dump(atlas, open(sys.argv[2], 'wb'))
)";

// Expected colours of the six vertices by the rule: raw[round(v (H-1)), round(u (W-1))], uvs
// clipped to [0, 1] first (as the preprocessing does).
const Eigen::Vector3f kRed(1, 0, 0), kGreen(0, 1, 0), kBlue(0, 0, 1), kWhite(1, 1, 1);
const std::vector<Eigen::Vector3f> kExpected = {kRed,   // (0, 0)   -> raw[0, 0]
                                                kGreen, // (1, 0)   -> raw[0, W-1]
                                                kBlue,  // (0, 1)   -> raw[H-1, 0]
                                                kWhite, // (1, 1)   -> raw[H-1, W-1]
                                                kBlue,  // (0.2, 0.9): bottom half, left half
                                                kBlue}; // (-0.1, 1.2) clipped to (0, 1)

// Colours at the mesh's vertices through the training sampler (evaluate_samples: bilinear
// texture lookup at the interpolated uv), one sample on each vertex.
std::vector<Eigen::Vector3f> sampled_vertex_colors(const Mesh& m) {
  geometry::SurfaceSamples s;
  s.face_ids.resize(m.num_vertices());
  s.barycentrics.setZero(m.num_vertices(), 3);
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    bool found = false;
    for (int64_t f = 0; f < m.num_faces() && !found; ++f)
      for (int k = 0; k < 3 && !found; ++k)
        if (m.faces(f, k) == v) s.face_ids[v] = static_cast<int>(f), s.barycentrics(v, k) = 1, found = true;
  }
  geometry::evaluate_samples(m, s);
  std::vector<Eigen::Vector3f> out;
  for (int64_t v = 0; v < m.num_vertices(); ++v) out.push_back(s.colors.row(v).transpose());
  return out;
}

void expect_colors(const std::vector<Eigen::Vector3f>& got, float tol, const std::string& what) {
  ASSERT_EQ(got.size(), kExpected.size()) << what;
  for (size_t i = 0; i < got.size(); ++i)
    EXPECT_LT((got[i] - kExpected[i]).cwiseAbs().maxCoeff(), tol)
        << what << ": vertex " << i << " is " << got[i].transpose() << ", the rule says " << kExpected[i].transpose();
}

TEST(XHumansAtlas, HandWrittenPickleFollowsTheDataSetsRule) {
  SPA_REQUIRE_NUMPY();
  spa::test::TempDir dir("spa_atlas_rule");
  const fs::path mesh = dir / "mesh-f00001.pkl", atlas = dir / "atlas-f00001.pkl";
  ASSERT_EQ(spa::test::run_python(kWriteQuad, {mesh.string(), atlas.string(), "8"}), 0);
  const Mesh m = read_xhumans_pkl_mesh(mesh, atlas);
  std::vector<Eigen::Vector3f> nearest;
  for (int64_t v = 0; v < m.num_vertices(); ++v) nearest.push_back(nearest_texel(m.texture, m.uvs(v, 0), m.uvs(v, 1)));
  expect_colors(nearest, 1e-6f, "nearest texel");
  expect_colors(sampled_vertex_colors(m), 1e-6f, "training sampler");
}

// X-Avatar's convert_mesh_pkl2obj: the same mesh as OBJ (v / vn / vt / f a/a/a, 1-based) with an
// MTL whose map_Kd is the raw atlas flipped top-bottom, saved as JPEG. Read with the OBJ
// convention, it must give the pickle's colours.
TEST(XHumansAtlas, ObjWithFlippedJpegMatchesThePickle) {
  SPA_REQUIRE_NUMPY();
  spa::test::TempDir dir("spa_atlas_obj");
  const fs::path mesh = dir / "mesh-f00001.pkl", atlas = dir / "atlas-f00001.pkl";
  ASSERT_EQ(spa::test::run_python(kWriteQuad, {mesh.string(), atlas.string(), "64"}), 0);
  const io::PyValue d = io::read_pickle(mesh);
  const io::NpyArray raw_atlas = io::read_pickle(atlas).as_array();
  const int n = static_cast<int>(raw_atlas.shape[0]);
  Image flipped(n, n, 3);
  const std::vector<uint8_t> px = raw_atlas.to_vector<uint8_t>();
  for (int y = 0; y < n; ++y)  // FLIP_TOP_BOTTOM, spelled out
    std::copy_n(px.begin() + static_cast<size_t>(n - 1 - y) * n * 3, n * 3, flipped.pixels.begin() + static_cast<size_t>(y) * n * 3);
  io::write_jpeg(dir / "atlas-f00001.jpg", flipped, 95);
  const std::vector<float> v = d.get("vertices")->as_array().to_vector<float>(), uv = d.get("uvs")->as_array().to_vector<float>();
  const std::vector<int64_t> f = d.get("faces")->as_array().to_vector<int64_t>();
  std::ofstream obj(dir / "mesh-f00001.obj");
  obj << "mtllib mesh-f00001.mtl\nusemtl atlasTextureMap\n";
  for (size_t i = 0; i < v.size(); i += 3) obj << "v " << v[i] << " " << v[i + 1] << " " << v[i + 2] << "\n";
  for (size_t i = 0; i < uv.size(); i += 2) obj << "vt " << uv[i] << " " << uv[i + 1] << "\n";
  for (size_t i = 0; i < f.size(); i += 3)
    obj << "f " << f[i] + 1 << "/" << f[i] + 1 << " " << f[i + 1] + 1 << "/" << f[i + 1] + 1 << " " << f[i + 2] + 1 << "/"
        << f[i + 2] + 1 << "\n";
  obj.close();
  std::ofstream(dir / "mesh-f00001.mtl") << "newmtl atlasTextureMap\nmap_Kd atlas-f00001.jpg\n";
  Mesh from_obj = io::read_obj(dir / "mesh-f00001.obj");
  // X-Avatar clips the uvs before its lookup; the out-of-range corner is clipped here too.
  from_obj.uvs = from_obj.uvs.cwiseMax(0.0f).cwiseMin(1.0f);
  expect_colors(sampled_vertex_colors(from_obj), 0.08f, "OBJ + flipped JPEG");  // JPEG rounding
  expect_colors(sampled_vertex_colors(read_xhumans_pkl_mesh(mesh, atlas)), 1e-6f, "pickle");
}

// make-subject's meshes_ply colours are a nearest-texel lookup of its own pickled atlas by the
// rule (up to the texel grid: the ply holds exact vertex colours, the atlas texels near them).
TEST(XHumansAtlas, SyntheticSubjectsPlyColoursFollowTheRuleOnItsPickle) {
  const fs::path take = tiny_subject("clothed") / "train/Take1";
  const io::PyValue d = io::read_pickle(take / "meshes_pkl/mesh-f00001.pkl");
  const io::NpyArray a = io::read_pickle(take / "meshes_pkl/atlas-f00001.pkl").as_array();
  const Mesh ply = io::read_ply(take / "meshes_ply/mesh-f00001.ply");
  ASSERT_EQ(a.shape.size(), 3u);
  const int64_t H = a.shape[0], W = a.shape[1];
  const std::vector<uint8_t> raw = a.to_vector<uint8_t>();
  const std::vector<float> verts = d.get("vertices")->as_array().to_vector<float>(), uvs = d.get("uvs")->as_array().to_vector<float>();
  const int64_t V = static_cast<int64_t>(verts.size() / 3);
  geometry::KdTree tree(ply.vertices);
  auto texel = [&](int64_t row, int64_t col) -> Eigen::Vector3f {
    const uint8_t* p = &raw[static_cast<size_t>((row * W + col) * 3)];
    return Eigen::Vector3f(p[0], p[1], p[2]) / 255.0f;
  };
  std::vector<float> err_rule, err_flipped;
  for (int64_t v = 0; v < V; v += 7) {
    float d2 = 0;
    const int64_t j = tree.nearest(&verts[static_cast<size_t>(3 * v)], &d2);
    ASSERT_LT(d2, 1e-10f);
    const float u = std::clamp(uvs[static_cast<size_t>(2 * v)], 0.0f, 1.0f), vv = std::clamp(uvs[static_cast<size_t>(2 * v + 1)], 0.0f, 1.0f);
    const int64_t col = std::lround(u * (W - 1)), row = std::lround(vv * (H - 1)), row_obj = std::lround((1 - vv) * (H - 1));
    const Eigen::Vector3f want = ply.colors.row(j).cast<float>().transpose() / 255.0f;
    err_rule.push_back((texel(row, col) - want).cwiseAbs().mean());
    err_flipped.push_back((texel(row_obj, col) - want).cwiseAbs().mean());
  }
  auto mean = [](const std::vector<float>& e) { return std::accumulate(e.begin(), e.end(), 0.0) / e.size(); };
  auto within = [](std::vector<float> e, float t) {
    return static_cast<double>(std::count_if(e.begin(), e.end(), [t](float x) { return x < t; })) / e.size();
  };
  ASSERT_GT(err_rule.size(), 1000u);
  EXPECT_GT(within(err_rule, 2.0f / 255), 0.9) << "mean error " << mean(err_rule);
  EXPECT_LT(mean(err_rule), 0.02);
  EXPECT_GT(mean(err_flipped), 5 * mean(err_rule)) << "the OBJ rule on the raw array should not match";
}

// The loader compares a frame's pkl atlas with its meshes_ply colours: quiet when they agree, one
// warning naming the reading that matches when the atlas is flipped, mirrored or BGR.
TEST(XHumansAtlas, LoaderNamesTheConventionThatMatches) {
  spa::test::TempDir dir("spa_atlas_check");
  const fs::path root = dir / "s";
  fs::copy(tiny_subject("clothed"), root, fs::copy_options::recursive);
  XHumansSubject s = open_xhumans(root, {"pkl", false});
  const std::optional<AtlasConventionReport> good = check_atlas_convention(s);
  ASSERT_TRUE(good.has_value());
  EXPECT_GT(good->compared, 300);
  EXPECT_EQ(good->best().name, "as read");
  EXPECT_FALSE(good->disagrees()) << good->as_read().mean_error;

  const fs::path atlas = s.train[0].texture;
  const io::NpyArray a = io::read_pickle(atlas).as_array();
  const int64_t H = a.shape[0], W = a.shape[1];
  const std::vector<uint8_t> raw = a.to_vector<uint8_t>();
  auto write_variant = [&](const std::function<void(int64_t, int64_t, const uint8_t*, uint8_t*)>& op) {
    std::vector<uint8_t> out(raw.size());
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x) op(y, x, &raw[static_cast<size_t>((y * W + x) * 3)], out.data());
    io::write_pickle(atlas, io::PyValue(io::make_npy<uint8_t>({H, W, 3}, out.data())));
  };
  const std::vector<std::pair<std::string, std::function<void(int64_t, int64_t, const uint8_t*, uint8_t*)>>> variants = {
      {"flipped top-bottom", [&](int64_t y, int64_t x, const uint8_t* p, uint8_t* o) { std::copy_n(p, 3, o + ((H - 1 - y) * W + x) * 3); }},
      {"mirrored left-right", [&](int64_t y, int64_t x, const uint8_t* p, uint8_t* o) { std::copy_n(p, 3, o + (y * W + W - 1 - x) * 3); }},
      {"BGR", [&](int64_t y, int64_t x, const uint8_t* p, uint8_t* o) {
         uint8_t* q = o + (y * W + x) * 3;
         q[0] = p[2], q[1] = p[1], q[2] = p[0];
       }}};
  spa::test::AllowWarnings allow;
  for (const auto& [name, op] : variants) {
    write_variant(op);
    const std::optional<AtlasConventionReport> bad = check_atlas_convention(open_xhumans(root, {"pkl", false}));
    ASSERT_TRUE(bad.has_value()) << name;
    EXPECT_TRUE(bad->disagrees()) << name << ": as read " << bad->as_read().mean_error;
    EXPECT_EQ(bad->best().name, name);
  }
}

}  // namespace
}  // namespace spa::data

namespace spa::data {
namespace {

// Frame ids as the data sets write them: X-Humans' 5 digits (mesh-f00012.pkl), and the 6-digit,
// 0-based ids of X-Avatar's GRAB conversion (preprocess_GRAB.py: str(i).zfill(6)).
TEST(XHumansFrameIds, DigitsOfAnyWidthAfterMeshF) {
  EXPECT_EQ(xhumans_frame_id("take/meshes_pkl/mesh-f00012.pkl"), "00012");
  EXPECT_EQ(xhumans_frame_id("SMPLX/mesh-f00012_smplx.pkl"), "00012");
  EXPECT_EQ(xhumans_frame_id("SMPLX/mesh-f000000_smplx.ply"), "000000");
  EXPECT_EQ(xhumans_frame_id("atlas-f00012.pkl"), "");
}

}  // namespace
}  // namespace spa::data
