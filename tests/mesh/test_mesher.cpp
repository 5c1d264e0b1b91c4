#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "spa/core/error.h"
#include "spa/geometry/inside_outside.h"
#include "spa/geometry/knn.h"
#include "spa/synth/analytic_shapes.h"
#include "spa/mesh/mesh_checks.h"
#include "spa/mesh/mesher.h"
#include "spa/mesh/spectral_poisson.h"

namespace spa::mesh {
using namespace spa::synth;  // the analytic test shapes
namespace {

struct Sample {
  MatX3f points, normals;
};

Sample sample_shape(const AnalyticShape& s, int64_t n, uint64_t seed = 1) {
  const Mesh gt = mesh_analytic_shape(s, 0.01);
  Sample out;
  sample_mesh_surface(gt, n, seed, &out.points, &out.normals);
  return out;
}

// Mean and max |signed distance| of the output vertices to the analytic surface.
std::pair<double, double> vertex_error(const Mesh& m, const AnalyticShape& s) {
  double sum = 0, mx = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    const double d = std::abs(s.distance(m.vertices.row(v).transpose()));
    sum += d;
    mx = std::max(mx, d);
  }
  return {sum / std::max<int64_t>(1, m.num_vertices()), mx};
}

void expect_good(const std::string& name, int components, double mean_tol, double max_tol) {
  const AnalyticShape shape = make_analytic_shape(name);
  const Sample s = sample_shape(shape, 20000);
  MesherStats st;
  const Mesh m = reconstruct_surface(s.points, s.normals, {}, &st);
  const TopologyReport r = check_topology(m);
  EXPECT_TRUE(r.watertight_outward()) << name << ": " << r.summary();
  EXPECT_EQ(r.components, components) << name << ": " << r.summary();
  const auto [mean, mx] = vertex_error(m, shape);
  EXPECT_LT(mean, mean_tol) << name << ": mean vertex distance to the true surface";
  EXPECT_LT(mx, max_tol) << name << ": max vertex distance to the true surface";
  EXPECT_EQ(m.normals.rows(), m.vertices.rows());
  EXPECT_GT(st.seconds, 0);
  EXPECT_GT(st.peak_bytes, 0u);
}

TEST(SpectralMesher, Sphere) { expect_good("sphere", 1, 0.002, 0.008); }
TEST(SpectralMesher, Torus) { expect_good("torus", 1, 0.002, 0.008); }
// 2 cm apart: the two surfaces must stay separate components.
TEST(SpectralMesher, TwoNearbySpheres) { expect_good("two_spheres", 2, 0.002, 0.008); }

TEST(SpectralMesher, VolumeMatchesSphere) {
  const AnalyticShape shape = make_analytic_shape("sphere");
  const Sample s = sample_shape(shape, 20000);
  const Mesh m = reconstruct_surface(s.points, s.normals);
  const double vol = 4.0 / 3.0 * M_PI * 0.125;
  EXPECT_NEAR(signed_volume(m.vertices, m.faces), vol, 0.02 * vol);
  // Vertex normals point outward (away from the centre).
  double dot = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) dot += m.normals.row(v).dot(m.vertices.row(v).normalized());
  EXPECT_GT(dot / m.num_vertices(), 0.95);
}

TEST(SpectralMesher, RobustToFlippedNormalsAndUnevenDensity) {
  const AnalyticShape shape = make_analytic_shape("sphere");
  Sample s = sample_shape(shape, 30000);
  // Keep all points with x > 0, one in three with x <= 0; flip 2 % of the normals.
  std::mt19937 rng(5);
  std::vector<int64_t> keep;
  for (int64_t i = 0; i < s.points.rows(); ++i)
    if (s.points(i, 0) > 0 || rng() % 3 == 0) keep.push_back(i);
  MatX3f p(keep.size(), 3), n(keep.size(), 3);
  for (size_t i = 0; i < keep.size(); ++i) {
    p.row(i) = s.points.row(keep[i]);
    n.row(i) = s.normals.row(keep[i]) * (rng() % 50 == 0 ? -1.f : 1.f);
  }
  const Mesh m = reconstruct_surface(p, n);
  const TopologyReport r = check_topology(m);
  EXPECT_TRUE(r.watertight_outward()) << r.summary();
  EXPECT_EQ(r.components, 1) << r.summary();
  const auto [mean, mx] = vertex_error(m, shape);
  EXPECT_LT(mean, 0.002);
  EXPECT_LT(mx, 0.02);
}

TEST(SpectralMesher, ExplicitResolutionSetsGrid) {
  const Sample s = sample_shape(make_analytic_shape("sphere"), 5000);
  MesherOptions o;
  o.resolution = 64;
  MesherStats st;
  reconstruct_surface(s.points, s.normals, o, &st);
  EXPECT_NEAR(st.voxel_size, 1.0 / 64, 1e-3);
  for (int d = 0; d < 3; ++d) {
    EXPECT_GE(st.grid[d], 65);
    EXPECT_EQ(st.grid[d] % 2, 0);
  }
}

// The mannequin's fingers are 1.5 cm thick with 5 mm gaps, sampled densely enough to show the
// gaps: grid cells clearly inside a finger must be inside the mesh, cells clearly in a gap outside.
TEST(SpectralMesher, FingersStaySeparate) {
  const AnalyticShape shape = make_analytic_shape("mannequin");
  const Mesh gt = mesh_analytic_shape(shape, 0.003);
  Sample s;
  sample_mesh_surface(gt, 51200, 3, &s.points, &s.normals);
  const Mesh m = reconstruct_surface(s.points, s.normals);
  geometry::GridSpec g;  // the right hand's four fingers, between palm and tips
  g.box = Eigen::AlignedBox3f(Eigen::Vector3f(0.355f, 0.70f, -0.045f), Eigen::Vector3f(0.385f, 0.74f, 0.045f));
  g.n[0] = 12, g.n[1] = 16, g.n[2] = 72;
  const std::vector<uint8_t> inside = geometry::grid_inside(m.vertices, m.faces, g);
  int gap = 0, gap_filled = 0, finger = 0, finger_lost = 0;
  for (int k = 0; k < g.n[2]; ++k)
    for (int j = 0; j < g.n[1]; ++j)
      for (int i = 0; i < g.n[0]; ++i) {
        const float d = shape.distance(g.center(i, j, k));
        const bool in = inside[g.index(i, j, k)];
        const bool between = std::abs(g.center(i, j, k).z()) < 0.03f;  // the three gaps, not outside the hand
        if (d > 0.0015f && between) ++gap, gap_filled += in;
        if (d < -0.0015f) ++finger, finger_lost += !in;
      }
  ASSERT_GT(gap, 50);
  ASSERT_GT(finger, 200);
  EXPECT_LT(gap_filled, gap / 50) << gap_filled << " of " << gap << " gap cells are inside the mesh (webbing)";
  EXPECT_LT(finger_lost, finger / 50) << finger_lost << " of " << finger << " finger cells are outside the mesh";
}

// A piece far under 1 % of the largest survives when points support it (a detached fingertip);
// bubbles from flipped normals do not (RobustToFlippedNormalsAndUnevenDensity).
TEST(SpectralMesher, KeepsSmallPiecesThePointsSupport) {
  AnalyticShape shape;
  SdfPrimitive big, small;
  big.a = big.b = Eigen::Vector3f(0, 0, 0);
  big.ra = big.rb = 0.5f;
  small.a = small.b = Eigen::Vector3f(0.6f, 0, 0);
  small.ra = small.rb = 0.025f;
  shape.parts = {big, small};
  const Sample s = sample_shape(shape, 40000);
  const Mesh m = reconstruct_surface(s.points, s.normals);
  const TopologyReport r = check_topology(m);
  EXPECT_EQ(r.components, 2) << r.summary();
  int64_t near_small = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) near_small += (m.vertices.row(v) - small.a.transpose()).norm() < 0.04f;
  EXPECT_GT(near_small, 20);
  EXPECT_LT(near_small, m.num_vertices() / 100) << "the small sphere is under 1 % of the mesh";
}

// Sparse points (spacing above the voxel) are projected onto their IMLS surface; that must be
// closer to the truth than the plain solve and keep the mesh closed.
TEST(SpectralMesher, SparsePointsAreProjectedCloser) {
  const AnalyticShape shape = make_analytic_shape("torus");
  const Sample s = sample_shape(shape, 3000);
  MesherStats auto_st, off_st;
  const Mesh projected = reconstruct_surface(s.points, s.normals, {}, &auto_st);
  MesherOptions off;
  off.project_to_points = 0;
  const Mesh plain = reconstruct_surface(s.points, s.normals, off, &off_st);
  EXPECT_TRUE(auto_st.projected);
  EXPECT_FALSE(off_st.projected);
  EXPECT_GT(auto_st.stage_seconds.count("projection"), 0u);
  const TopologyReport r = check_topology(projected);
  EXPECT_TRUE(r.watertight_outward()) << r.summary();
  EXPECT_EQ(r.components, 1) << r.summary();
  const double e_projected = vertex_error(projected, shape).first, e_plain = vertex_error(plain, shape).first;
  EXPECT_LT(e_projected, 0.7 * e_plain) << "mean vertex distance: projected " << e_projected << " plain " << e_plain;
  // Points denser than the voxels are not projected by default.
  MesherOptions coarse;
  coarse.voxel_size = 0.01;
  MesherStats dense_st;
  const Sample dense = sample_shape(shape, 40000);
  reconstruct_surface(dense.points, dense.normals, coarse, &dense_st);
  EXPECT_FALSE(dense_st.projected);
  MesherOptions bad;
  bad.project_to_points = 2;
  EXPECT_THROW(reconstruct_surface(s.points, s.normals, bad), Error);
}

TEST(SpectralPoisson, FftFriendlySizes) {
  EXPECT_EQ(fft_friendly_size(1), 2);
  EXPECT_EQ(fft_friendly_size(97), 98);
  EXPECT_EQ(fft_friendly_size(121), 126);
  EXPECT_EQ(fft_friendly_size(128), 128);
}

// A sphere's points with a cap cut away: the solve closes the hole with a surface no point asked
// for; trim_voxels removes it and leaves the rim open, the rest as it was.
TEST(SpectralMesher, TrimOpensTheCapOverAHole) {
  const AnalyticShape shape = make_analytic_shape("sphere");
  const Sample all = sample_shape(shape, 20000);
  const float top = all.points.col(2).maxCoeff();
  std::vector<int64_t> kept;
  for (int64_t i = 0; i < all.points.rows(); ++i)
    if (all.points(i, 2) < top - 0.3f * top) kept.push_back(i);
  MatX3f p(static_cast<int64_t>(kept.size()), 3), n(static_cast<int64_t>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) p.row(i) = all.points.row(kept[i]), n.row(i) = all.normals.row(kept[i]);
  // Vertices farther than d from every point.
  const geometry::KdTree tree(p);
  auto far_vertices = [&](const Mesh& m, float d) {
    int64_t count = 0;
    for (int64_t v = 0; v < m.num_vertices(); ++v) {
      float d2 = 0;
      tree.nearest(m.vertices.row(v).data(), &d2);
      count += d2 > d * d;
    }
    return count;
  };
  MesherStats st;
  const Mesh untrimmed = reconstruct_surface(p, n, {}, &st);
  // The cap bulges up to the grid's top face, which cuts a few edges open (30 here).
  const TopologyReport before = check_topology(untrimmed);
  const float cap = static_cast<float>(6 * st.voxel_size);
  EXPECT_GT(far_vertices(untrimmed, cap), 20) << "no cap over the hole to trim";
  MesherOptions o;
  o.trim_voxels = 3;
  const Mesh trimmed = reconstruct_surface(p, n, o, &st);
  const TopologyReport r = check_topology(trimmed);
  EXPECT_GT(r.boundary_edges, before.boundary_edges + 100) << r.summary() << " (untrimmed: " << before.summary() << ")";
  EXPECT_EQ(r.nonmanifold_edges, 0) << r.summary();
  EXPECT_EQ(r.components, 1) << r.summary();
  EXPECT_GT(st.trimmed_faces, 0);
  EXPECT_EQ(far_vertices(trimmed, cap), 0) << "the cap is still there";
  EXPECT_EQ(trimmed.normals.rows(), trimmed.num_vertices());
  EXPECT_GT(trimmed.num_faces(), untrimmed.num_faces() * 3 / 5) << "trimmed more than the cap";
  o.trim_voxels = -1;
  EXPECT_THROW(reconstruct_surface(p, n, o), spa::Error);
}

TEST(Open3dMesher, SphereWithDensityAndTrimming) {
  const AnalyticShape shape = make_analytic_shape("sphere");
  const Sample s = sample_shape(shape, 3000);
  MesherOptions o;
  o.name = "open3d";
  o.depth = 5;
  const Mesh m = reconstruct_surface(s.points, s.normals, o);
  ASSERT_TRUE(m.vertex_properties.count("density"));
  EXPECT_EQ(m.vertex_properties.at("density").rows(), m.num_vertices());
  EXPECT_LT(vertex_error(m, shape).first, 0.02);  // depth 5: 1.1 m / 32 cells
  o.trim_quantile = 0.2;
  const Mesh t = reconstruct_surface(s.points, s.normals, o);
  EXPECT_LT(t.num_vertices(), m.num_vertices());
  EXPECT_GT(t.num_vertices(), m.num_vertices() / 2);
}

TEST(Mesher, RejectsDegenerateInput) {
  const Sample s = sample_shape(make_analytic_shape("sphere"), 100);
  auto expect_error = [](const MatX3f& p, const MatX3f& n, const std::string& what, MesherOptions o = {}) {
    try {
      reconstruct_surface(p, n, o);
      ADD_FAILURE() << "no error for " << what;
    } catch (const spa::Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error(MatX3f(0, 3), MatX3f(0, 3), "got 0 points");
  expect_error(s.points.topRows(3), s.normals.topRows(3), "got 3 points");
  expect_error(s.points, s.normals.topRows(50), "normals has 50 rows");
  MatX3f same = MatX3f::Ones(100, 3);
  expect_error(same, s.normals, "identical");
  MatX3f nan = s.points;
  nan(17, 1) = std::numeric_limits<float>::quiet_NaN();
  expect_error(nan, s.normals, "point 17 is not finite");
  MatX3f inf = s.normals;
  inf(4, 2) = std::numeric_limits<float>::infinity();
  expect_error(s.points, inf, "normal 4 is not finite");
  MatX3f zero = s.normals;
  zero.row(9).setZero();
  expect_error(s.points, zero, "normal 9 is zero");
  MesherOptions bad;
  bad.name = "marching";
  expect_error(s.points, s.normals, "valid: spectral, open3d", bad);
  EXPECT_EQ(mesher_names(), (std::vector<std::string>{"spectral", "open3d"}));
}

}  // namespace
}  // namespace spa::mesh
