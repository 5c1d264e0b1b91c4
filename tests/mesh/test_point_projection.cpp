#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "spa/core/error.h"
#include "spa/synth/analytic_shapes.h"
#include "spa/mesh/point_projection.h"

namespace spa::mesh {
using namespace spa::synth;  // the analytic test shapes
namespace {

// Points on the unit sphere, with outward normals.
void sphere_points(int64_t n, MatX3f* p, MatX3f* nrm) {
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  p->resize(n, 3);
  for (int64_t i = 0; i < n; ++i) {
    Eigen::Vector3f v(g(rng), g(rng), g(rng));
    p->row(i) = v.normalized();
  }
  *nrm = *p;
}

TEST(PointProjection, PullsAnInflatedSphereBack) {
  MatX3f p, n;
  sphere_points(20000, &p, &n);
  Mesh m = mesh_analytic_shape(make_analytic_shape("sphere"), 0.02);  // radius 0.5: scale to 1.03
  m.vertices *= 2.06f;
  m.normals = per_vertex_normals(m.vertices, m.faces);
  PointProjectionOptions o;
  o.radius = 0.02;
  o.max_move = 0.1;
  const PointProjectionStats st = project_to_points(p, n, o, &m);
  double err = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) err += std::abs(m.vertices.row(v).norm() - 1.0);
  err /= m.num_vertices();
  EXPECT_LT(err, 0.003) << "mean |r - 1| after projection (was 0.03)";
  EXPECT_NEAR(st.mean_move, 0.03, 0.005);
  EXPECT_EQ(st.clamped, 0);
  EXPECT_EQ(st.unsupported, 0);
}

TEST(PointProjection, ClampsTheMoveAndSkipsOpposingNormals) {
  MatX3f p, n;
  sphere_points(5000, &p, &n);
  Mesh m = mesh_analytic_shape(make_analytic_shape("sphere"), 0.05);
  m.vertices *= 2.2f;  // 10 % out
  m.normals = per_vertex_normals(m.vertices, m.faces);
  const MatX3f before = m.vertices;
  PointProjectionOptions o;
  o.radius = 0.05;
  o.max_move = 0.02;
  const PointProjectionStats st = project_to_points(p, n, o, &m);
  EXPECT_EQ(st.clamped, m.num_vertices());
  EXPECT_NEAR((m.vertices - before).rowwise().norm().maxCoeff(), 0.02, 1e-4);
  // Flipped mesh normals: every neighbour disagrees, so nothing moves.
  Mesh flipped = m;
  flipped.normals = -flipped.normals;
  const MatX3f kept = flipped.vertices;
  const PointProjectionStats none = project_to_points(p, n, o, &flipped);
  EXPECT_EQ(none.unsupported, flipped.num_vertices());
  EXPECT_EQ((flipped.vertices - kept).norm(), 0.f);
}

TEST(PointProjection, RejectsBadOptions) {
  MatX3f p, n;
  sphere_points(100, &p, &n);
  Mesh m = mesh_analytic_shape(make_analytic_shape("sphere"), 0.1);
  m.normals = per_vertex_normals(m.vertices, m.faces);
  PointProjectionOptions o;
  EXPECT_THROW(project_to_points(p, n, o, &m), Error);  // radius 0
  o.radius = 0.1;
  o.max_move = 0.1;
  Mesh no_normals = m;
  no_normals.normals.resize(0, 3);
  EXPECT_THROW(project_to_points(p, n, o, &no_normals), Error);
  EXPECT_THROW(project_to_points(p, n.topRows(50), o, &m), Error);
}

}  // namespace
}  // namespace spa::mesh
