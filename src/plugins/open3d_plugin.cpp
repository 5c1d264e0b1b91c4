// libspa_open3d.so: Open3D's screened Poisson and samplers behind spa::mesh::Open3dApi
// (spa/mesh/open3d_plugin.h). Built and loaded apart from the core so that only the "open3d"
// mesher and the Open3D benchmarks pay for loading Open3D (issue #23).
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>

#include <algorithm>
#include <exception>

#include "spa/mesh/open3d_plugin.h"

namespace {

using spa::MatX3f;
using spa::MatX3i;
using spa::MatX3u8;

std::string poisson(const MatX3f& points, const MatX3f& normals, int depth, int threads, double trim_quantile,
                    MatX3f* vertices, MatX3i* faces, std::vector<double>* density) try {
  open3d::geometry::PointCloud pcd;
  pcd.points_.resize(points.rows());
  pcd.normals_.resize(points.rows());
  for (int64_t i = 0; i < points.rows(); ++i) {
    pcd.points_[i] = points.row(i).cast<double>().transpose();
    pcd.normals_[i] = normals.row(i).cast<double>().transpose().normalized();
  }
  const auto level = open3d::utility::GetVerbosityLevel();
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  auto [tm, dens] = open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
      pcd, static_cast<size_t>(depth), 0.f, 1.1f, false, std::max(1, threads));
  open3d::utility::SetVerbosityLevel(level);
  if (trim_quantile > 0 && !dens.empty()) {
    std::vector<double> sorted = dens;
    const size_t q = static_cast<size_t>(trim_quantile * (sorted.size() - 1));
    std::nth_element(sorted.begin(), sorted.begin() + q, sorted.end());
    const double thr = sorted[q];
    std::vector<bool> drop(dens.size());
    std::vector<double> kept;
    for (size_t i = 0; i < dens.size(); ++i) {
      drop[i] = dens[i] < thr;
      if (!drop[i]) kept.push_back(dens[i]);
    }
    tm->RemoveVerticesByMask(drop);
    dens = std::move(kept);
  }
  vertices->resize(static_cast<int64_t>(tm->vertices_.size()), 3);
  for (size_t i = 0; i < tm->vertices_.size(); ++i) vertices->row(i) = tm->vertices_[i].cast<float>().transpose();
  faces->resize(static_cast<int64_t>(tm->triangles_.size()), 3);
  for (size_t i = 0; i < tm->triangles_.size(); ++i) faces->row(i) = tm->triangles_[i].transpose();
  *density = std::move(dens);
  return {};
} catch (const std::exception& e) {
  return std::string("Open3D screened Poisson failed: ") + e.what();
}

void* mesh_create(const MatX3f& vertices, const MatX3u8& colors, const MatX3f& normals, const MatX3i& faces) {
  auto* m = new open3d::geometry::TriangleMesh();
  for (int64_t v = 0; v < vertices.rows(); ++v) {
    m->vertices_.emplace_back(vertices.row(v).cast<double>().transpose());
    if (colors.rows() == vertices.rows()) m->vertex_colors_.emplace_back(colors.row(v).cast<double>().transpose() / 255.0);
    if (normals.rows() == vertices.rows()) m->vertex_normals_.emplace_back(normals.row(v).cast<double>().transpose());
  }
  for (int64_t f = 0; f < faces.rows(); ++f) m->triangles_.emplace_back(faces.row(f).transpose());
  m->ComputeTriangleNormals();
  return m;
}

void mesh_free(void* mesh) { delete static_cast<open3d::geometry::TriangleMesh*>(mesh); }

int64_t sample_uniform(void* mesh, int64_t n) {
  auto* m = static_cast<open3d::geometry::TriangleMesh*>(mesh);
  return static_cast<int64_t>(m->SamplePointsUniformly(static_cast<size_t>(n), true)->points_.size());
}

int64_t sample_poisson_disk(void* mesh, int64_t n) {
  auto* m = static_cast<open3d::geometry::TriangleMesh*>(mesh);
  return static_cast<int64_t>(m->SamplePointsPoissonDisk(static_cast<size_t>(n), 5, nullptr, true)->points_.size());
}

const spa::mesh::Open3dApi kApi = [] {
  spa::mesh::Open3dApi a;
  a.poisson = poisson;
  a.mesh_create = mesh_create;
  a.mesh_free = mesh_free;
  a.sample_uniform = sample_uniform;
  a.sample_poisson_disk = sample_poisson_disk;
  return a;
}();

}  // namespace

extern "C" __attribute__((visibility("default"))) const spa::mesh::Open3dApi* spa_open3d_plugin_api() {
  return &kApi;
}
