// Tests of geometry's closest points and inside/outside grid (moved from eval with the code, issue #20).
#include <gtest/gtest.h>

#include <random>

#include "eval/shapes.h"
#include "spa/core/error.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/inside_outside.h"

using namespace spa;
using spa::test::make_sphere;

TEST(ClosestPoint, TriangleMatchesDenseSampling) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3f a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Eigen::Vector3f p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const float d = (geometry::closest_point_on_triangle(p, a, b, c) - p).norm();
    float best = 1e9f;
    const int n = 300;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const float s = float(i) / n, t = float(j) / n;
        best = std::min(best, (a + s * (b - a) + t * (c - a) - p).norm());
      }
    EXPECT_LE(d, best + 1e-5f) << "trial " << trial;
    EXPECT_GE(d, best - 0.02f) << "trial " << trial;  // the dense grid is only this fine
  }
  // Degenerate triangle (collinear): distance to the segment.
  const Eigen::Vector3f q = geometry::closest_point_on_triangle({0, 1, 0}, {-1, 0, 0}, {0, 0, 0}, {1, 0, 0});
  EXPECT_NEAR((q - Eigen::Vector3f(0, 0, 0)).norm(), 0, 1e-6);
}

TEST(ClosestPoint, QueryMatchesBruteForce) {
  const Mesh m = make_sphere(0.5f, {0.1f, -0.2f, 0.3f}, 12, 24);
  const geometry::ClosestPointQuery q(m.vertices, m.faces);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  MatX3f Q(200, 3);
  for (int i = 0; i < Q.rows(); ++i) Q.row(i) << u(rng), u(rng), u(rng);
  const auto res = q.query_all(Q);
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::Vector3f p = Q.row(i);
    float best = 1e9f;
    for (int64_t f = 0; f < m.num_faces(); ++f)
      best = std::min(best, (geometry::closest_point_on_triangle(p, m.vertices.row(m.faces(f, 0)), m.vertices.row(m.faces(f, 1)),
                                                             m.vertices.row(m.faces(f, 2))) - p).norm());
    EXPECT_NEAR(res[i].distance, best, 1e-6f) << "query " << i;
    EXPECT_NEAR((res[i].point - p).norm(), res[i].distance, 1e-6f);
  }
}

TEST(InsideOutside, SphereVolume) {
  const float r = 0.4f;
  const Mesh m = make_sphere(r, Eigen::Vector3f::Zero(), 64, 128);
  geometry::GridSpec g;
  g.box = Eigen::AlignedBox3f(Eigen::Vector3f::Constant(-0.5f), Eigen::Vector3f::Constant(0.5f));
  g.n[0] = g.n[1] = g.n[2] = 64;
  const auto in = geometry::grid_inside(m.vertices, m.faces, g);
  int64_t count = 0;
  for (auto v : in) count += v;
  const double vol = count * std::pow(1.0 / 64, 3), want = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(vol / want, 1.0, 0.01);
  EXPECT_TRUE(in[g.index(32, 32, 32)]);
  EXPECT_FALSE(in[g.index(0, 0, 0)]);
}
