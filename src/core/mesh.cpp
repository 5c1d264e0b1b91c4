#include "spa/core/mesh.h"

#include <Eigen/Geometry>
#include <cmath>

#include "spa/core/error.h"

namespace spa {

void validate_mesh(const Mesh& m, const std::string& what) {
  const int64_t V = m.num_vertices();
  for (int64_t f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      SPA_CHECK(m.faces(f, k) >= 0 && m.faces(f, k) < V, "{}: face {} references vertex {}, but the mesh has {} vertices",
                what, f, m.faces(f, k), V);
  auto rows_ok = [&](int64_t rows, const char* name) {
    SPA_CHECK(rows == 0 || rows == V, "{}: {} has {} rows, expected 0 or {} (one per vertex)", what, name, rows, V);
  };
  rows_ok(m.normals.rows(), "normals");
  rows_ok(m.colors.rows(), "colors");
  rows_ok(m.labels.rows(), "labels");
  for (const auto& [name, values] : m.vertex_properties) rows_ok(values.rows(), name.c_str());
  for (int64_t v = 0; v < V; ++v)
    SPA_CHECK(m.vertices.row(v).allFinite(), "{}: vertex {} is not finite ({}, {}, {})", what, v, m.vertices(v, 0),
              m.vertices(v, 1), m.vertices(v, 2));
}

MatX3f per_face_normals(const MatX3f& V, const MatX3i& F) {
  MatX3f N(F.rows(), 3);
  for (int64_t f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3f a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    N.row(f) = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
  }
  return N;
}

VecXf face_areas(const MatX3f& V, const MatX3i& F) {
  VecXf A(F.rows());
  for (int64_t f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3f a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    A[f] = 0.5f * (b - a).cross(c - a).norm();
  }
  return A;
}

MatX3f per_vertex_normals(const MatX3f& V, const MatX3i& F) {
  MatX3f N = MatX3f::Zero(V.rows(), 3);
  for (int64_t f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3f a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3f n = (b - a).cross(c - a);  // length = 2 * area: area weighting for free
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n.transpose();
  }
  for (int64_t v = 0; v < V.rows(); ++v) {
    const float len = N.row(v).norm();
    if (len > 0) N.row(v) /= len;
  }
  return N;
}

}  // namespace spa
