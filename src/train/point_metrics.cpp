#include "spa/train/point_metrics.h"

#include <algorithm>
#include <numeric>
#include <random>

#include "spa/avatar/pose_avatar.h"
#include "spa/core/error.h"
#include "spa/core/progress.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/surface_distance.h"

namespace spa::train {
namespace {

MatX3f rows(const MatX3f& m, const std::vector<int64_t>& idx) {
  MatX3f out(static_cast<int64_t>(idx.size()), 3);
  for (size_t i = 0; i < idx.size(); ++i) out.row(static_cast<int64_t>(i)) = m.row(idx[i]);
  return out;
}

}  // namespace

PointMetrics point_metrics(const MatX3f& pred, const MatX3f& pn, const MatX3f& gt, const MatX3f& gn) {
  SPA_CHECK(pred.rows() > 0 && gt.rows() > 0, "point_metrics: empty point set (pred {}, gt {})", pred.rows(), gt.rows());
  SPA_CHECK(pn.rows() == pred.rows() && gn.rows() == gt.rows(), "point_metrics: normals must match the points");
  const geometry::KdTree tp(pred), tg(gt);
  const geometry::OneWayDistance p2g = geometry::one_way_to_points(pred, pn, tg, gn);
  const geometry::OneWayDistance g2p = geometry::one_way_to_points(gt, gn, tp, pn);
  // chamfer_figures' CD and NC, summed in the order the training logs were recorded with.
  return {500.0 * (p2g.mean + g2p.mean), 0.5 * (p2g.nc + g2p.nc)};
}

SplitMetrics evaluate_split(const avatar::Avatar& avatar, const body::SmplxModel& model,
                            const std::vector<data::FrameRef>& frames, const SplitEvalOptions& o) {
  SPA_CHECK(!frames.empty(), "evaluate_split: the split has no frames");
  std::vector<data::FrameRef> refs = frames;
  if (o.max_frames > 0 && static_cast<int>(refs.size()) > o.max_frames) {
    // Evenly spaced frames, so a subset still covers every take.
    std::vector<data::FrameRef> sub;
    for (int i = 0; i < o.max_frames; ++i) sub.push_back(refs[i * refs.size() / o.max_frames]);
    refs = sub;
  }
  SplitMetrics m;
  Progress prog("evaluate", static_cast<int64_t>(refs.size()));
  for (size_t fi = 0; fi < refs.size(); ++fi) {
    const auto f = data::load_frame(refs[fi], model);
    const auto gt = geometry::sample_surface(f.scan, o.samples, o.seed + fi);
    // Avatar: posed points in world coordinates, subsampled to as many points as the scan samples
    // so both sides of the Chamfer distance have the same density.
    const auto posed = avatar::pose_avatar(avatar, model, f.params, {true, false});
    MatX3f ap = to_matx3f(posed.points[0]), an = to_matx3f(posed.normals[0]);
    if (ap.rows() > o.samples) {
      std::vector<int64_t> idx(ap.rows());
      std::iota(idx.begin(), idx.end(), 0);
      std::mt19937_64 rng(o.seed + 7919 * fi);
      for (int64_t i = 0; i < o.samples; ++i) std::swap(idx[i], idx[i + rng() % (idx.size() - i)]);
      idx.resize(o.samples);
      ap = rows(ap, idx);
      an = rows(an, idx);
    }
    const auto a = point_metrics(ap, an, gt.points, gt.normals);
    // The posed body model alone (its own fit of this frame): the bar the avatar must beat.
    Mesh body_mesh;
    body_mesh.vertices = to_matx3f(model.forward(f.params).vertices[0]);
    body_mesh.faces = to_matx3i(model.faces());
    const auto bs = geometry::sample_surface(body_mesh, o.samples, o.seed + 104729 * (fi + 1));
    const auto b = point_metrics(bs.points, bs.normals, gt.points, gt.normals);
    m.avatar.cd_mm += a.cd_mm;
    m.avatar.nc += a.nc;
    m.body.cd_mm += b.cd_mm;
    m.body.nc += b.nc;
    ++m.frames;
    prog.tick();
  }
  for (auto* p : {&m.avatar, &m.body}) {
    p->cd_mm /= m.frames;
    p->nc /= m.frames;
  }
  return m;
}

}  // namespace spa::train
