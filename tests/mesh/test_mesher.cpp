#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "spa/core/error.h"
#include "spa/mesh/analytic_shapes.h"
#include "spa/mesh/mesh_checks.h"
#include "spa/mesh/mesher.h"
#include "spa/mesh/spectral_poisson.h"

namespace spa::mesh {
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

TEST(SpectralPoisson, FftFriendlySizes) {
  EXPECT_EQ(fft_friendly_size(1), 2);
  EXPECT_EQ(fft_friendly_size(97), 98);
  EXPECT_EQ(fft_friendly_size(121), 126);
  EXPECT_EQ(fft_friendly_size(128), 128);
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
