#include "spa/mesh/point_projection.h"

#include <ATen/Parallel.h>

#include <atomic>
#include <cmath>
#include <vector>

#include "spa/core/error.h"
#include "spa/geometry/knn.h"

namespace spa::mesh {

PointProjectionStats project_to_points(const MatX3f& points, const MatX3f& normals,
                                       const PointProjectionOptions& o, Mesh* m) {
  SPA_CHECK(o.radius > 0 && o.max_move > 0 && o.neighbours >= 1,
            "project_to_points: radius {} and max_move {} must be > 0 and neighbours {} >= 1", o.radius, o.max_move,
            o.neighbours);
  SPA_CHECK(points.rows() == normals.rows() && points.rows() > 0,
            "project_to_points: {} points and {} normals (need the same non-zero count)", points.rows(),
            normals.rows());
  SPA_CHECK(m->normals.rows() == m->vertices.rows(),
            "project_to_points: the mesh has {} vertex normals for {} vertices", m->normals.rows(),
            m->vertices.rows());
  const geometry::KdTree tree(points);
  const int64_t V = m->vertices.rows();
  const int k = static_cast<int>(std::min<int64_t>(o.neighbours, points.rows()));
  const double inv_r2 = 1.0 / (o.radius * o.radius);
  std::vector<double> moved(V, 0.0);
  std::atomic<int64_t> clamped{0}, unsupported{0};
  at::parallel_for(0, V, 2048, [&](int64_t b, int64_t e) {
    std::vector<int64_t> idx(k);
    std::vector<float> d2(k);
    int64_t local_clamped = 0, local_unsupported = 0;
    for (int64_t v = b; v < e; ++v) {
      const Eigen::Vector3f x = m->vertices.row(v);
      const Eigen::Vector3f vn = m->normals.row(v);
      const int c = tree.knn(x.data(), k, idx.data(), d2.data());
      // Moments of the agreeing neighbours, in coordinates centred at the vertex (numerics).
      double sw = 0, spn = 0, spp = 0;
      Eigen::Vector3d sp = Eigen::Vector3d::Zero(), sn = Eigen::Vector3d::Zero();
      for (int i = 0; i < c; ++i) {
        const Eigen::Vector3d n = normals.row(idx[i]).cast<double>().normalized();
        if (n.dot(vn.cast<double>()) < o.normal_agreement) continue;
        const double w = std::exp(-double(d2[i]) * inv_r2);
        const Eigen::Vector3d p = (points.row(idx[i]) - x.transpose()).cast<double>().transpose();
        sw += w;
        sp += w * p;
        sn += w * n;
        spn += w * p.dot(n);
        spp += w * p.squaredNorm();
      }
      if (sw < 1e-300) {
        ++local_unsupported;
        continue;
      }
      sp /= sw, sn /= sw, spn /= sw, spp /= sw;
      // Algebraic sphere s(y) = u0 + u.y + u4 |y|^2 fitted to positions and normals (APSS's closed
      // form); u4 = 0 is a plane. Exact on spheres and planes, so no O(r^2 / R) drift on fingers.
      const double denom = spp - sp.squaredNorm();
      const double u4 = denom > 1e-12 * spp ? 0.5 * (spn - sp.dot(sn)) / denom : 0.0;
      const Eigen::Vector3d u = sn - 2 * u4 * sp;
      const double u0 = -u.dot(sp) - u4 * spp;
      // Newton steps toward s = 0 along its gradient, from the vertex (y = 0).
      Eigen::Vector3d y = Eigen::Vector3d::Zero();
      bool ok = true;
      for (int it = 0; it < 3 && ok; ++it) {
        const Eigen::Vector3d grad = u + 2 * u4 * y;
        const double g2 = grad.squaredNorm();
        ok = g2 > 1e-24;
        if (ok) y -= (u0 + u.dot(y) + u4 * y.squaredNorm()) / g2 * grad;
      }
      if (!ok || !y.allFinite()) {
        ++local_unsupported;
        continue;
      }
      Eigen::Vector3d dx = y;
      double len = dx.norm();
      if (len > o.max_move) {
        dx *= o.max_move / len;
        len = o.max_move;
        ++local_clamped;
      }
      m->vertices.row(v) = (x.cast<double>() + dx).cast<float>().transpose();
      moved[v] = len;
    }
    clamped += local_clamped;
    unsupported += local_unsupported;
  });
  PointProjectionStats st;
  double sum = 0;
  for (double d : moved) sum += d;
  st.mean_move = V ? sum / double(V) : 0;
  st.clamped = clamped;
  st.unsupported = unsupported;
  return st;
}

}  // namespace spa::mesh
