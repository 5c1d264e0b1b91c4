#include "spa/eval/surface_metrics.h"

#include <ATen/Parallel.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "spa/core/error.h"
#include "spa/eval/closest_point.h"
#include "spa/eval/inside_outside.h"

namespace spa::eval {

namespace {

// Uniform double in [0, 1) from the top 53 bits: the same stream on every standard library.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct PointCloudAdaptor {
  MatX3f points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points.rows()); }
  float kdtree_get_pt(size_t i, size_t d) const { return points(static_cast<int64_t>(i), static_cast<int>(d)); }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using KdIndex = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointCloudAdaptor>,
                                                    PointCloudAdaptor, 3, uint32_t>;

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

void check_surface(const Mesh& m, const char* what) {
  validate_mesh(m, what);
  SPA_CHECK(m.num_faces() > 0, "compare_meshes: the {} mesh has no faces ({} vertices): metrics need a surface", what,
            m.num_vertices());
  const double area = face_areas(m.vertices, m.faces).cast<double>().sum();
  SPA_CHECK(area > 0, "compare_meshes: the {} mesh has zero surface area", what);
}

struct Direction {
  double mean = 0, max = 0, nc = 0;
  int64_t count = 0;
  Eigen::AlignedBox3f box;
};

// Distances and normal consistency from `points` (on a face of `from_normals`) to the surface of `to`.
Direction one_way(const MatX3f& points, const VecXi& faces, const MatX3f& from_normals, const ClosestPointQuery& to,
                  const MatX3f& to_normals, const std::vector<uint8_t>& keep) {
  const std::vector<ClosestPoint> cp = to.query_all(points);
  Direction d;
  double sum = 0, nsum = 0;
  for (int64_t i = 0; i < points.rows(); ++i) {
    if (!keep[i]) continue;
    sum += cp[i].distance;
    d.max = std::max(d.max, static_cast<double>(cp[i].distance));
    nsum += std::abs(from_normals.row(faces[i]).dot(to_normals.row(cp[i].face)));
    d.box.extend(Eigen::Vector3f(points.row(i)));
    ++d.count;
  }
  if (d.count) d.mean = sum / d.count, d.nc = nsum / d.count;
  return d;
}

std::vector<uint8_t> apply_mask(const MatX3f& points, const SampleMask* mask) {
  std::vector<uint8_t> keep(points.rows(), 1);
  if (!mask) return keep;
  at::parallel_for(0, points.rows(), 256, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) keep[i] = (*mask)(points.row(i).transpose()) ? 1 : 0;
  });
  return keep;
}

}  // namespace

void sample_mesh_surface(const MatX3f& V, const MatX3i& F, int64_t n, uint64_t seed, MatX3f* points, VecXi* face_ids) {
  SPA_CHECK(n >= 1, "sample_mesh_surface: need at least one sample, got {}", n);
  SPA_CHECK(F.rows() > 0, "sample_mesh_surface: the mesh has no faces");
  const VecXf areas = face_areas(V, F);
  std::vector<double> cdf(F.rows());
  double total = 0;
  for (int64_t f = 0; f < F.rows(); ++f) cdf[f] = (total += areas[f]);
  SPA_CHECK(total > 0, "sample_mesh_surface: the mesh has zero surface area");
  std::mt19937_64 rng(seed);
  points->resize(n, 3);
  face_ids->resize(n);
  for (int64_t i = 0; i < n; ++i) {
    const double r = uniform01(rng) * total;
    int64_t f = std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin();
    f = std::min<int64_t>(f, F.rows() - 1);
    while (areas[f] <= 0 && f > 0) --f;  // r fell on a zero-area face's (empty) interval edge
    // Uniform on the triangle: sqrt trick (Osada et al. 2002).
    const double s = std::sqrt(uniform01(rng)), t = uniform01(rng);
    const double wa = 1 - s, wb = s * (1 - t), wc = s * t;
    const Eigen::Vector3d p = wa * V.row(F(f, 0)).cast<double>() + wb * V.row(F(f, 1)).cast<double>() +
                              wc * V.row(F(f, 2)).cast<double>();
    points->row(i) = p.cast<float>().transpose();
    (*face_ids)[i] = static_cast<int32_t>(f);
  }
}

SampleMask nearest_vertex_mask(const MatX3f& vertices, const std::vector<bool>& member) {
  SPA_CHECK(vertices.rows() > 0, "nearest_vertex_mask: no vertices");
  SPA_CHECK(static_cast<int64_t>(member.size()) == vertices.rows(),
            "nearest_vertex_mask: membership has {} entries, expected {} (one per vertex)", member.size(),
            vertices.rows());
  struct State {
    PointCloudAdaptor cloud;
    std::unique_ptr<KdIndex> index;
    std::vector<bool> member;
  };
  auto s = std::make_shared<State>();
  s->cloud.points = vertices;
  s->member = member;
  s->index = std::make_unique<KdIndex>(3, s->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  s->index->buildIndex();
  return [s](const Eigen::Vector3f& p) {
    uint32_t idx = 0;
    float d2 = 0;
    s->index->knnSearch(p.data(), 1, &idx, &d2);
    return static_cast<bool>(s->member[idx]);
  };
}

SurfaceMetrics compare_meshes(const Mesh& pred, const Mesh& gt, const MetricOptions& o, const SampleMask* mask) {
  SPA_CHECK(o.samples >= 1, "compare_meshes: samples must be >= 1, got {}", o.samples);
  SPA_CHECK(o.iou_grid >= 1 && o.iou_grid <= 1024, "compare_meshes: iou_grid must be in 1..1024, got {}", o.iou_grid);
  check_surface(pred, "predicted");
  check_surface(gt, "ground-truth");

  // Different streams for the two meshes, so identical meshes are not sampled at identical points.
  MatX3f ps, gs;
  VecXi pf, gf;
  sample_mesh_surface(pred.vertices, pred.faces, o.samples, o.seed * 2 + 0, &ps, &pf);
  sample_mesh_surface(gt.vertices, gt.faces, o.samples, o.seed * 2 + 1, &gs, &gf);
  const std::vector<uint8_t> pkeep = apply_mask(ps, mask), gkeep = apply_mask(gs, mask);

  const MatX3f pn = per_face_normals(pred.vertices, pred.faces), gn = per_face_normals(gt.vertices, gt.faces);
  const ClosestPointQuery pq(pred.vertices, pred.faces), gq(gt.vertices, gt.faces);
  const Direction p2g = one_way(ps, pf, pn, gq, gn, pkeep);
  const Direction g2p = one_way(gs, gf, gn, pq, pn, gkeep);
  SPA_CHECK(p2g.count > 0 && g2p.count > 0,
            "compare_meshes: the mask keeps {} of {} predicted and {} of {} ground-truth samples; both must be > 0",
            p2g.count, ps.rows(), g2p.count, gs.rows());

  SurfaceMetrics m;
  m.cd_pred_to_gt_mm = 1000 * p2g.mean;
  m.cd_gt_to_pred_mm = 1000 * g2p.mean;
  m.cd_mm = 0.5 * (m.cd_pred_to_gt_mm + m.cd_gt_to_pred_mm);
  m.cd_max_mm = 1000 * 0.5 * (p2g.max + g2p.max);
  m.nc = 0.5 * (p2g.nc + g2p.nc);
  m.pred_samples = p2g.count;
  m.gt_samples = g2p.count;
  // The authors' "IoU": axis-aligned boxes (of the meshes, or of the selected samples under a mask).
  m.bbox_iou = mask ? box_iou(p2g.box, g2p.box) : box_iou(vertex_box(pred.vertices), vertex_box(gt.vertices));

  // Volumetric IoU on the cell centres of a grid over the joint bounding box.
  GridSpec grid;
  grid.box = vertex_box(pred.vertices).merged(vertex_box(gt.vertices));
  grid.n[0] = grid.n[1] = grid.n[2] = o.iou_grid;
  const std::vector<uint8_t> a = grid_inside(pred.vertices, pred.faces, grid);
  const std::vector<uint8_t> b = grid_inside(gt.vertices, gt.faces, grid);
  int64_t inter = 0, uni = 0, cells = grid.count();
  if (mask) {
    // The mask only matters where either solid is; evaluating it there keeps the KD-tree queries few.
    std::vector<uint8_t> in_mask(grid.count(), 0);
    at::parallel_for(0, grid.n[2], 1, [&](int64_t k0, int64_t k1) {
      for (int k = static_cast<int>(k0); k < k1; ++k)
        for (int j = 0; j < grid.n[1]; ++j)
          for (int i = 0; i < grid.n[0]; ++i) {
            const int64_t c = grid.index(i, j, k);
            if (a[c] || b[c]) in_mask[c] = (*mask)(grid.center(i, j, k)) ? 1 : 0;
          }
    });
    for (int64_t c = 0; c < grid.count(); ++c)
      if (in_mask[c]) inter += a[c] && b[c], uni += a[c] || b[c];
  } else {
    for (int64_t c = 0; c < grid.count(); ++c) inter += a[c] && b[c], uni += a[c] || b[c];
  }
  m.iou = uni > 0 ? static_cast<double>(inter) / uni : 0.0;
  m.iou_cells = cells;
  return m;
}

}  // namespace spa::eval
