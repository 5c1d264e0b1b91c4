#include "spa/eval/surface_metrics.h"

#include <ATen/Parallel.h>

#include <memory>

#include "spa/core/error.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/surface_distance.h"
#include "spa/geometry/surface_sampling.h"

namespace spa::eval {

namespace {

void check_surface(const Mesh& m, const char* what) {
  validate_mesh(m, what);
  SPA_CHECK(m.num_faces() > 0, "compare_meshes: the {} mesh has no faces ({} vertices): metrics need a surface", what,
            m.num_vertices());
  const double area = face_areas(m.vertices, m.faces).cast<double>().sum();
  SPA_CHECK(area > 0, "compare_meshes: the {} mesh has zero surface area", what);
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

SampleMask nearest_vertex_mask(const MatX3f& vertices, const std::vector<bool>& member) {
  SPA_CHECK(vertices.rows() > 0, "nearest_vertex_mask: no vertices");
  SPA_CHECK(static_cast<int64_t>(member.size()) == vertices.rows(),
            "nearest_vertex_mask: membership has {} entries, expected {} (one per vertex)", member.size(),
            vertices.rows());
  struct State {
    geometry::KdTree tree;
    std::vector<bool> member;
  };
  // Leaf size 10: the tree this mask was recorded with (exact ties resolve the same way).
  auto s = std::make_shared<State>(State{geometry::KdTree(vertices, 10), member});
  return [s](const Eigen::Vector3f& p) { return static_cast<bool>(s->member[s->tree.nearest(p.data())]); };
}

SurfaceMetrics compare_meshes(const Mesh& pred, const Mesh& gt, const MetricOptions& o, const SampleMask* mask) {
  SPA_CHECK(o.samples >= 1, "compare_meshes: samples must be >= 1, got {}", o.samples);
  SPA_CHECK(o.iou_grid >= 1 && o.iou_grid <= 1024, "compare_meshes: iou_grid must be in 1..1024, got {}", o.iou_grid);
  check_surface(pred, "predicted");
  check_surface(gt, "ground-truth");

  // Different streams for the two meshes, so identical meshes are not sampled at identical points.
  using geometry::SampleStream;
  const geometry::SurfaceSamples ps = geometry::sample_surface(pred, o.samples, o.seed * 2 + 0, SampleStream::Mt64);
  const geometry::SurfaceSamples gs = geometry::sample_surface(gt, o.samples, o.seed * 2 + 1, SampleStream::Mt64);
  const std::vector<uint8_t> pkeep = apply_mask(ps.points, mask), gkeep = apply_mask(gs.points, mask);

  const MatX3f pn = per_face_normals(pred.vertices, pred.faces), gn = per_face_normals(gt.vertices, gt.faces);
  const geometry::ClosestPointQuery pq(pred.vertices, pred.faces), gq(gt.vertices, gt.faces);
  const geometry::OneWayDistance p2g = geometry::one_way_to_surface(ps.points, ps.normals, gq, gn, &pkeep);
  const geometry::OneWayDistance g2p = geometry::one_way_to_surface(gs.points, gs.normals, pq, pn, &gkeep);
  SPA_CHECK(p2g.count > 0 && g2p.count > 0,
            "compare_meshes: the mask keeps {} of {} predicted and {} of {} ground-truth samples; both must be > 0",
            p2g.count, ps.points.rows(), g2p.count, gs.points.rows());

  const geometry::ChamferFigures f = geometry::chamfer_figures(p2g, g2p);
  SurfaceMetrics m;
  m.cd_pred_to_gt_mm = f.a_to_b_mm;
  m.cd_gt_to_pred_mm = f.b_to_a_mm;
  m.cd_mm = f.cd_mm;
  m.cd_max_mm = f.cd_max_mm;
  m.nc = f.nc;
  m.pred_samples = p2g.count;
  m.gt_samples = g2p.count;
  // The authors' "IoU": axis-aligned boxes (of the meshes, or of the selected samples under a mask).
  m.bbox_iou = mask ? geometry::box_iou(p2g.box, g2p.box)
                    : geometry::box_iou(geometry::vertex_box(pred.vertices), geometry::vertex_box(gt.vertices));
  const geometry::VolumeIou v = geometry::volumetric_iou(pred, gt, o.iou_grid, mask);
  m.iou = v.iou;
  m.iou_cells = v.cells;
  return m;
}

}  // namespace spa::eval
