#include "spa/geometry/closest_point.h"

#include <ATen/Parallel.h>

#include <cmath>
#include <limits>

#include "spa/core/error.h"

namespace spa::geometry {

namespace {
Eigen::Vector3f closest_on_segment(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3f ab = b - a;
  const float len2 = ab.squaredNorm();
  if (len2 <= 0) return a;
  const float t = std::clamp((p - a).dot(ab) / len2, 0.0f, 1.0f);
  return a + t * ab;
}
}  // namespace

Eigen::Vector3f closest_point_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                          const Eigen::Vector3f& c) {
  // Voronoi-region walk of Ericson (2005), section 5.1.5.
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const float denom = va + vb + vc;
  if (!(std::abs(denom) > 0) || !std::isfinite(1.0f / denom)) {
    // Degenerate (zero-area) triangle: the closest of its three edges.
    Eigen::Vector3f best = closest_on_segment(p, a, b);
    for (const Eigen::Vector3f& q : {closest_on_segment(p, b, c), closest_on_segment(p, c, a)})
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    return best;
  }
  const float v = vb / denom, w = vc / denom;
  return a + ab * v + ac * w;
}

namespace {
struct QueryState {
  const MatX3f* V;
  const MatX3i* F;
  Eigen::Vector3f p;
  ClosestPoint best;
};

bool on_primitive(RTCPointQueryFunctionArguments* args) {
  auto* s = static_cast<QueryState*>(args->userPtr);
  const int64_t f = args->primID;
  const Eigen::Vector3f a = s->V->row((*s->F)(f, 0)), b = s->V->row((*s->F)(f, 1)), c = s->V->row((*s->F)(f, 2));
  const Eigen::Vector3f q = closest_point_on_triangle(s->p, a, b, c);
  const float d = (q - s->p).norm();
  if (d < args->query->radius || s->best.face < 0) {
    s->best = {q, f, d};
    args->query->radius = d;  // shrink the search sphere: Embree prunes BVH nodes beyond it
    return true;
  }
  return false;
}
}  // namespace

ClosestPointQuery::ClosestPointQuery(const MatX3f& vertices, const MatX3i& faces)
    : vertices_(vertices), faces_(faces), scene_(EmbreeScene::triangles(vertices, faces)) {}

ClosestPoint ClosestPointQuery::query(const Eigen::Vector3f& p) const {
  QueryState s{&vertices_, &faces_, p, {}};
  RTCPointQuery q;
  q.x = p.x(), q.y = p.y(), q.z = p.z(), q.time = 0;
  q.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext ctx;
  rtcInitPointQueryContext(&ctx);
  rtcPointQuery(scene_.scene(), &q, &ctx, on_primitive, &s);
  SPA_CHECK(s.best.face >= 0, "closest point: no triangle found for query ({}, {}, {})", p.x(), p.y(), p.z());
  return s.best;
}

std::vector<ClosestPoint> ClosestPointQuery::query_all(const MatX3f& Q) const {
  std::vector<ClosestPoint> out(Q.rows());
  at::parallel_for(0, Q.rows(), 256, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) out[i] = query(Q.row(i).transpose());
  });
  return out;
}

}  // namespace spa::geometry
