#include <gtest/gtest.h>

#include <random>

#include "spa/core/error.h"
#include "spa/mesh/marching_cubes.h"
#include "spa/mesh/mesh_checks.h"

namespace spa::mesh {
namespace {

struct Grid {
  std::vector<float> v;
  GridView view;
  Grid(int nx, int ny, int nz, double h, std::array<double, 3> origin) : v(size_t(nx) * ny * nz) {
    view.data = v.data();
    view.dims = {nx, ny, nz};
    view.stride_i = int64_t(ny) * nz;
    view.stride_j = nz;
    view.origin = origin;
    view.h = h;
  }
  float& at(int i, int j, int k) { return v[i * view.stride_i + j * view.stride_j + k]; }
};

TEST(MarchingCubes, SphereIsClosedOutwardAndAccurate) {
  const int n = 41;
  const double h = 0.05;
  Grid g(n, n, n, h, {-1, -1, -1});
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        g.at(i, j, k) = static_cast<float>(Eigen::Vector3d(-1 + i * h, -1 + j * h, -1 + k * h).norm() - 0.7);
  MatX3f V;
  MatX3i F;
  marching_cubes(g.view, 0.f, &V, &F);
  const TopologyReport r = check_topology(V, F);
  EXPECT_TRUE(r.watertight_outward()) << r.summary();
  EXPECT_EQ(r.components, 1);
  EXPECT_NEAR(r.signed_volume, 4.0 / 3.0 * M_PI * 0.343, 0.01 * 4.0 / 3.0 * M_PI * 0.343);
  double worst = 0;
  for (int64_t v = 0; v < V.rows(); ++v) worst = std::max(worst, std::abs(V.row(v).cast<double>().norm() - 0.7));
  EXPECT_LT(worst, 0.01) << "vertex off the sphere";
}

// Random fields hit every ambiguous configuration: the face rule must still give a closed,
// edge-manifold, consistently oriented surface (a positive border keeps it inside the grid).
TEST(MarchingCubes, RandomFieldsAreClosedAndManifold) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(-1, 1);
  for (int trial = 0; trial < 4; ++trial) {
    const int n = 18;
    Grid g(n, n + 1, n + 2, 1.0, {0, 0, 0});
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n + 1; ++j)
        for (int k = 0; k < n + 2; ++k) {
          const bool border = i == 0 || j == 0 || k == 0 || i == n - 1 || j == n || k == n + 1;
          g.at(i, j, k) = border ? 1.f : U(rng);
        }
    MatX3f V;
    MatX3i F;
    marching_cubes(g.view, 0.f, &V, &F);
    const TopologyReport r = check_topology(V, F);
    EXPECT_GT(F.rows(), 1000);
    EXPECT_TRUE(r.closed()) << r.summary();
    EXPECT_TRUE(r.oriented()) << r.summary();
    EXPECT_EQ(r.degenerate_faces, 0);
    EXPECT_GT(r.signed_volume, 0) << "inside (negative) regions are enclosed, volume must be positive";
  }
}

TEST(MarchingCubes, RejectsTinyGrid) {
  Grid g(1, 3, 3, 1.0, {0, 0, 0});
  MatX3f V;
  MatX3i F;
  EXPECT_THROW(marching_cubes(g.view, 0.f, &V, &F), spa::Error);
}

TEST(MeshChecks, DetectsOpenFlippedAndNonManifold) {
  // Tetrahedron, counter-clockwise seen from outside.
  MatX3f V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  MatX3i F(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  TopologyReport r = check_topology(V, F);
  EXPECT_TRUE(r.watertight_outward()) << r.summary();
  EXPECT_EQ(r.edges, 6);
  EXPECT_NEAR(r.signed_volume, 1.0 / 6.0, 1e-6);

  MatX3i open = F.topRows(3);
  r = check_topology(V, open);
  EXPECT_EQ(r.boundary_edges, 3);
  EXPECT_FALSE(r.closed());

  MatX3i flipped = F;
  std::swap(flipped(3, 1), flipped(3, 2));
  r = check_topology(V, flipped);
  EXPECT_EQ(r.misoriented_edges, 3);
  EXPECT_FALSE(r.oriented());

  MatX3i inward = F;
  for (int64_t f = 0; f < 4; ++f) std::swap(inward(f, 1), inward(f, 2));
  r = check_topology(V, inward);
  EXPECT_TRUE(r.closed() && r.oriented());
  EXPECT_LT(r.signed_volume, 0);
  EXPECT_FALSE(r.watertight_outward());

  MatX3i extra(5, 3);
  extra << F, 0, 1, 2;
  r = check_topology(V, extra);
  EXPECT_GE(r.nonmanifold_edges, 3);

  MatX3i degenerate(1, 3);
  degenerate << 0, 0, 1;
  EXPECT_EQ(check_topology(V, degenerate).degenerate_faces, 1);
}

}  // namespace
}  // namespace spa::mesh
