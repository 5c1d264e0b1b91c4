#include "spa/geometry/surface_distance.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "spa/geometry/inside_outside.h"
#include "spa/geometry/surface_sampling.h"

namespace spa::geometry {

namespace {

// Sums per-sample distances d and |cos| c over the kept samples, in sample order.
OneWayDistance accumulate(const MatX3f& points, const std::vector<double>& d, const std::vector<double>& c,
                          const std::vector<uint8_t>* keep) {
  OneWayDistance r;
  double sum = 0, nsum = 0;
  for (int64_t i = 0; i < points.rows(); ++i) {
    if (keep && !(*keep)[i]) continue;
    sum += d[i];
    r.max = std::max(r.max, d[i]);
    nsum += c[i];
    r.box.extend(Eigen::Vector3f(points.row(i)));
    ++r.count;
  }
  if (r.count) r.mean = sum / r.count, r.nc = nsum / r.count;
  return r;
}

void check_inputs(const MatX3f& points, const MatX3f& normals, const std::vector<uint8_t>* keep, const char* who) {
  SPA_CHECK(normals.rows() == points.rows(), "{}: {} normals for {} points", who, normals.rows(), points.rows());
  SPA_CHECK(!keep || static_cast<int64_t>(keep->size()) == points.rows(), "{}: keep has {} entries for {} points", who,
            keep ? keep->size() : 0, points.rows());
}

}  // namespace

OneWayDistance one_way_to_points(const MatX3f& points, const MatX3f& normals, const KdTree& to, const MatX3f& to_normals,
                                 const std::vector<uint8_t>* keep) {
  check_inputs(points, normals, keep, "one_way_to_points");
  SPA_CHECK(to.size() > 0 && to_normals.rows() == to.size(), "one_way_to_points: {} target points with {} normals",
            to.size(), to_normals.rows());
  const int64_t n = points.rows();
  std::vector<double> d(n), c(n);
  at::parallel_for(0, n, 1024, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      float d2 = 0;
      const int64_t j = to.nearest(points.row(i).data(), &d2);
      d[i] = std::sqrt(static_cast<double>(d2));
      c[i] = std::abs(static_cast<double>(normals.row(i).dot(to_normals.row(j))));
    }
  });
  return accumulate(points, d, c, keep);
}

OneWayDistance one_way_to_surface(const MatX3f& points, const MatX3f& normals, const ClosestPointQuery& to,
                                  const MatX3f& to_face_normals, const std::vector<uint8_t>* keep) {
  check_inputs(points, normals, keep, "one_way_to_surface");
  const std::vector<ClosestPoint> cp = to.query_all(points);
  const int64_t n = points.rows();
  std::vector<double> d(n), c(n);
  for (int64_t i = 0; i < n; ++i) {
    d[i] = cp[i].distance;
    c[i] = std::abs(normals.row(i).dot(to_face_normals.row(cp[i].face)));
  }
  return accumulate(points, d, c, keep);
}

ChamferFigures chamfer_figures(const OneWayDistance& ab, const OneWayDistance& ba) {
  ChamferFigures f;
  f.a_to_b_mm = 1000 * ab.mean;
  f.b_to_a_mm = 1000 * ba.mean;
  f.cd_mm = 0.5 * (f.a_to_b_mm + f.b_to_a_mm);
  f.cd_max_mm = 1000 * 0.5 * (ab.max + ba.max);
  f.nc = 0.5 * (ab.nc + ba.nc);
  return f;
}

Eigen::AlignedBox3f vertex_box(const MatX3f& V) {
  Eigen::AlignedBox3f b;
  for (int64_t i = 0; i < V.rows(); ++i) b.extend(Eigen::Vector3f(V.row(i)));
  return b;
}

double box_iou(const Eigen::AlignedBox3f& a, const Eigen::AlignedBox3f& b) {
  if (a.isEmpty() || b.isEmpty()) return 0;
  const double inter = a.intersects(b) ? a.intersection(b).volume() : 0.0;
  const double uni = a.volume() + b.volume() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

VolumeIou volumetric_iou(const Mesh& pred, const Mesh& gt, int n, const std::function<bool(const Eigen::Vector3f&)>* mask) {
  SPA_CHECK(n >= 1 && n <= 1024, "volumetric_iou: grid must be in 1..1024, got {}", n);
  GridSpec grid;
  grid.box = vertex_box(pred.vertices).merged(vertex_box(gt.vertices));
  grid.n[0] = grid.n[1] = grid.n[2] = n;
  const std::vector<uint8_t> a = grid_inside(pred.vertices, pred.faces, grid);
  const std::vector<uint8_t> b = grid_inside(gt.vertices, gt.faces, grid);
  // The mask only matters where either solid is; evaluating it there keeps the KD-tree queries few.
  std::vector<uint8_t> in_mask(grid.count(), mask ? 0 : 1);
  if (mask)
    at::parallel_for(0, grid.n[2], 1, [&](int64_t k0, int64_t k1) {
      for (int k = static_cast<int>(k0); k < k1; ++k)
        for (int j = 0; j < grid.n[1]; ++j)
          for (int i = 0; i < grid.n[0]; ++i) {
            const int64_t c = grid.index(i, j, k);
            if (a[c] || b[c]) in_mask[c] = (*mask)(grid.center(i, j, k)) ? 1 : 0;
          }
    });
  int64_t inter = 0, uni = 0;
  for (int64_t c = 0; c < grid.count(); ++c)
    if (in_mask[c]) inter += a[c] && b[c], uni += a[c] || b[c];
  VolumeIou r;
  r.iou = uni > 0 ? static_cast<double>(inter) / uni : 0.0;
  r.cells = grid.count();
  return r;
}

SurfaceDistance compare_surfaces(const Mesh& pred, const Mesh& gt, int64_t n, uint64_t seed) {
  const SurfaceSamples p = sample_surface(pred, n, seed, SampleStream::Mt64StdReal);
  const SurfaceSamples g = sample_surface(gt, n, seed + 1, SampleStream::Mt64StdReal);
  const KdTree tp(p.points), tg(g.points);
  const OneWayDistance p2g = one_way_to_points(p.points, p.normals, tg, g.normals);
  const OneWayDistance g2p = one_way_to_points(g.points, g.normals, tp, p.normals);
  SurfaceDistance r;
  r.cd_mm = 500.0 * (p2g.mean + g2p.mean);  // = chamfer_figures' cd_mm, in the order the benchmarks were recorded
  r.nc = 0.5 * (p2g.nc + g2p.nc);
  r.p2s_max_mm = 1000.0 * p2g.max;
  return r;
}

}  // namespace spa::geometry
