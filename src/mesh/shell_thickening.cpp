#include "spa/mesh/shell_thickening.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

#include "spa/core/error.h"
#include "spa/geometry/knn.h"

namespace spa::mesh {

ShellThickening thicken_thin_shells(const MatX3f& points, const MatX3f& normals, const ShellThickeningOptions& o) {
  SPA_CHECK(o.target > 0 && o.lateral > 0 && o.smoothing >= 0 && o.crossed >= 0 && o.crossed < o.target &&
                o.detect >= 0 && o.detect <= o.target,
            "thicken_thin_shells: target {} and lateral {} must be > 0, smoothing {} >= 0, crossed {} in [0, target), "
            "detect {} in [0, target]",
            o.target, o.lateral, o.smoothing, o.crossed, o.detect);
  SPA_CHECK(points.rows() == normals.rows(), "thicken_thin_shells: {} points but {} normals", points.rows(),
            normals.rows());
  const int64_t N = points.rows();
  MatX3f U = normals.rowwise().normalized();
  const geometry::KdTree tree(points);
  const float lateral2 = static_cast<float>(o.lateral * o.lateral);
  const float target = static_cast<float>(o.target);
  const float crossed = static_cast<float>(o.crossed);
  const float detect = o.detect > 0 ? static_cast<float>(o.detect) : target;
  constexpr float inf = std::numeric_limits<float>::infinity();
  VecXf raw = VecXf::Zero(N), thickness = VecXf::Constant(N, inf), cap = VecXf::Constant(N, inf);
  // The nearest opposed point at depth s_min..depth along sign * n, within `lateral` of the normal
  // line. The candidates fill a cylinder; one ball query around its centre finds them all and
  // returns ~4x fewer points than a ball around the point itself. Behind, the depth is `detect`
  // (the search costs what the thinnest sheet asked for, not the target); in front it is `target`
  // and s_min is `crossed` (nearer opposed points are the sheet's own other side pushed through
  // it by noise, not a gap to keep open). Only thin points look in front (for the gap cap).
  auto opposed_within = [&](int64_t p, float sign, float s_min, float depth) {
    const Eigen::Vector3f x = points.row(p), n = U.row(p);
    const Eigen::Vector3f centre = x + (sign * 0.5f * depth) * n;
    float best = inf;
    for (const auto& [j, d2] : tree.radius(centre.data(), 0.25f * depth * depth + lateral2)) {
      if (j == p || n.dot(U.row(j)) >= o.opposed_cos) continue;
      const Eigen::Vector3f d = points.row(j).transpose() - x;
      const float s = sign * d.dot(n);
      if (s < s_min || s > depth || d.squaredNorm() - s * s > lateral2) continue;
      best = std::min(best, s);
    }
    return best;
  };
  at::parallel_for(0, N, 1024, [&](int64_t b, int64_t e) {
    for (int64_t p = b; p < e; ++p) {
      const float behind = opposed_within(p, -1, 0, detect);  // the other side of a sheet
      thickness[p] = behind;
      if (!(behind < detect)) continue;
      // Never close a gap (two fingers, an arm and the torso): each side takes at most gap_share
      // of the clearance in front of it.
      cap[p] = o.gap_share * opposed_within(p, 1, crossed, target);
      raw[p] = std::min(0.5f * (target - behind), cap[p]);
    }
  });
  // Average the offsets over each side of a sheet so that a missed opposite sample does not dent
  // it and the thickening fades out where the sheet meets the body.
  VecXf offset = raw;
  const int64_t thin = (raw.array() > 0).count();
  if (o.smoothing > 0 && thin > 0) {
    MatX3f sheet_points(thin, 3);
    for (int64_t p = 0, t = 0; p < N; ++p)
      if (raw[p] > 0) sheet_points.row(t++) = points.row(p);
    const geometry::KdTree thin_tree(sheet_points);
    const float r2 = static_cast<float>(o.smoothing * o.smoothing), inv = 1.0f / (0.5f * r2);
    at::parallel_for(0, N, 1024, [&](int64_t b, int64_t e) {
      for (int64_t p = b; p < e; ++p) {
        float near2 = 0;
        thin_tree.nearest(points.row(p).data(), &near2);
        if (near2 > r2) continue;  // no sheet within reach: most of a body
        double sw = 0, s = 0;
        for (const auto& [j, d2] : tree.radius(points.row(p).data(), r2)) {
          if (U.row(p).dot(U.row(j)) < 0.5f) continue;  // the other side, or a rim
          const double w = std::exp(-double(d2) * inv);
          sw += w;
          s += w * raw[j];
        }
        float limit = cap[p];
        if (!std::isfinite(limit))  // a neighbour of a sheet: its own gap was not measured yet
          limit = o.gap_share * opposed_within(p, 1, crossed, target);
        offset[p] = std::min(sw > 0 ? static_cast<float>(s / sw) : raw[p], limit);
      }
    });
  }
  ShellThickening out;
  out.offset = offset;
  out.points = points + (U.array().colwise() * offset.array()).matrix();
  out.unit_normals = std::move(U);
  out.thin_points = (offset.array() > 0).count();
  out.min_thickness = out.thin_points ? static_cast<double>(thickness.minCoeff()) : 0.0;
  return out;
}

int64_t undo_thickening(const ShellThickening& thick, double radius, Mesh* m) {
  SPA_CHECK(radius > 0, "undo_thickening: radius {} must be > 0", radius);
  SPA_CHECK(m->normals.rows() == m->vertices.rows(), "undo_thickening: the mesh has {} vertex normals for {} vertices",
            m->normals.rows(), m->vertices.rows());
  if (thick.thin_points == 0) return 0;
  const int64_t N = thick.points.rows();
  SPA_CHECK(thick.unit_normals.rows() == N && thick.offset.rows() == N,
            "undo_thickening: {} normals and {} offsets for {} points", thick.unit_normals.rows(), thick.offset.rows(), N);
  const MatX3f& U = thick.unit_normals;
  MatX3f thin(thick.thin_points, 3);
  for (int64_t p = 0, t = 0; p < N; ++p)
    if (thick.offset[p] > 0) thin.row(t++) = thick.points.row(p);
  const geometry::KdTree thin_tree(thin), tree(thick.points);
  const double reach = 2 * radius + thick.offset.maxCoeff();
  const float reach2 = static_cast<float>(reach * reach);
  const double inv = 1.0 / (2 * radius * radius);
  constexpr int k = 12;
  std::atomic<int64_t> moved{0};
  at::parallel_for(0, m->vertices.rows(), 2048, [&](int64_t b, int64_t e) {
    int64_t idx[k];
    float d2[k];
    int64_t local = 0;
    for (int64_t v = b; v < e; ++v) {
      const Eigen::Vector3f x = m->vertices.row(v);
      float near2 = 0;
      if (thin_tree.nearest(x.data(), &near2) < 0 || near2 > reach2) continue;
      const Eigen::Vector3f vn = m->normals.row(v).normalized();
      const int c = tree.knn(x.data(), k, idx, d2);
      double sw = 0;
      Eigen::Vector3d disp = Eigen::Vector3d::Zero();
      for (int i = 0; i < c; ++i) {
        const Eigen::Vector3f u = U.row(idx[i]);
        if (u.dot(vn) < 0.3f) continue;  // the other side of the sheet
        const double w = std::exp(-double(d2[i]) * inv);
        sw += w;
        disp += w * double(thick.offset[idx[i]]) * u.cast<double>();
      }
      if (sw < 1e-300) continue;
      m->vertices.row(v) -= (disp / sw).cast<float>().transpose();
      ++local;
    }
    moved += local;
  });
  return moved.load();
}

}  // namespace spa::mesh
