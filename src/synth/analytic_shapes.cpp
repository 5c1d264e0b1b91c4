#include "spa/synth/analytic_shapes.h"

#include <ATen/Parallel.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/mesh/marching_cubes.h"

namespace spa::synth {
namespace {

using V3 = Eigen::Vector3f;

float smooth_min(float a, float b, float k) {
  if (k <= 0) return std::min(a, b);
  const float h = std::max(k - std::abs(a - b), 0.f) / k;
  return std::min(a, b) - h * h * k * 0.25f;
}

// Inigo Quilez's exact round-cone distance.
float round_cone(const V3& p, const V3& a, const V3& b, float r1, float r2) {
  const V3 ba = b - a;
  const float l2 = ba.squaredNorm();
  if (l2 < 1e-12f) return (p - a).norm() - r1;
  const float rr = r1 - r2, a2 = l2 - rr * rr, il2 = 1.f / l2;
  const V3 pa = p - a;
  const float y = pa.dot(ba), z = y - l2;
  const float x2 = (pa * l2 - ba * y).squaredNorm(), y2 = y * y * l2, z2 = z * z * l2;
  const float k = (rr > 0 ? 1.f : rr < 0 ? -1.f : 0.f) * rr * rr * x2;
  if ((z > 0 ? 1.f : z < 0 ? -1.f : 0.f) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - r2;
  if ((y > 0 ? 1.f : y < 0 ? -1.f : 0.f) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - r1;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

void bounds(const SdfPrimitive& s, V3* lo, V3* hi) {
  switch (s.kind) {
    case SdfPrimitive::RoundCone: {
      const float r = std::max(s.ra, s.rb);
      *lo = s.a.cwiseMin(s.b).array() - r;
      *hi = s.a.cwiseMax(s.b).array() + r;
      break;
    }
    case SdfPrimitive::Torus:
      *lo = s.a - V3(s.ra + s.rb, s.rb, s.ra + s.rb);
      *hi = s.a + V3(s.ra + s.rb, s.rb, s.ra + s.rb);
      break;
    case SdfPrimitive::RoundBox:
      *lo = s.a - s.b;
      *hi = s.a + s.b;
      break;
  }
}

}  // namespace

float SdfPrimitive::distance(const V3& p) const {
  switch (kind) {
    case RoundCone: return round_cone(p, a, b, ra, rb);
    case Torus: {
      const V3 q = p - a;
      const float x = std::sqrt(q.x() * q.x() + q.z() * q.z()) - ra;
      return std::sqrt(x * x + q.y() * q.y()) - rb;
    }
    case RoundBox: {
      const V3 q = (p - a).cwiseAbs() - (b.array() - ra).matrix();
      return q.cwiseMax(0.f).norm() + std::min(q.maxCoeff(), 0.f) - ra;
    }
  }
  return 0;
}

float AnalyticShape::distance(const V3& p) const {
  float d = 1e9f;
  for (const auto& s : parts) d = smooth_min(d, s.distance(p), s.blend);
  return d;
}

Eigen::AlignedBox3f AnalyticShape::box() const {
  Eigen::AlignedBox3f box(V3::Constant(1e9f), V3::Constant(-1e9f));
  for (const auto& s : parts) {
    V3 lo, hi;
    bounds(s, &lo, &hi);
    box.min() = box.min().cwiseMin(lo);
    box.max() = box.max().cwiseMax(hi);
  }
  return box;
}

AnalyticShape make_analytic_shape(const std::string& name) {
  AnalyticShape s;
  s.name = name;
  auto cone = [&](V3 a, V3 b, float ra, float rb, float blend) {
    SdfPrimitive p;
    p.a = a, p.b = b, p.ra = ra, p.rb = rb, p.blend = blend;
    s.parts.push_back(p);
  };
  if (name == "sphere") {
    cone(V3::Zero(), V3::Zero(), 0.5f, 0.5f, 0);
  } else if (name == "two_spheres") {
    cone(V3(-0.31f, 0, 0), V3(-0.31f, 0, 0), 0.3f, 0.3f, 0);
    cone(V3(0.31f, 0, 0), V3(0.31f, 0, 0), 0.3f, 0.3f, 0);
  } else if (name == "torus") {
    SdfPrimitive p;
    p.kind = SdfPrimitive::Torus;
    p.ra = 0.5f, p.rb = 0.2f;
    s.parts.push_back(p);
  } else if (name == "mannequin") {
    // Y up, metres, A-pose with the hands hanging beside the thighs, palms facing them.
    const float k = 0.03f;
    cone(V3(0, 0.95f, 0), V3(0, 1.33f, 0), 0.14f, 0.16f, 0);          // torso
    cone(V3(-0.07f, 0.93f, 0), V3(0.07f, 0.93f, 0), 0.13f, 0.13f, k);  // pelvis
    cone(V3(0, 1.40f, 0), V3(0, 1.52f, 0), 0.055f, 0.05f, k);          // neck
    cone(V3(0, 1.60f, 0.01f), V3(0, 1.63f, 0.0f), 0.095f, 0.09f, k);   // head
    cone(V3(0.095f, 1.60f, 0), V3(0.095f, 1.60f, 0), 0.02f, 0.02f, 0.01f);   // ears
    cone(V3(-0.095f, 1.60f, 0), V3(-0.095f, 1.60f, 0), 0.02f, 0.02f, 0.01f);
    for (float side : {-1.f, 1.f}) {
      const auto X = [&](float x) { return side * x; };
      cone(V3(X(0.17f), 1.38f, 0), V3(X(0.29f), 1.12f, 0), 0.055f, 0.045f, k);   // upper arm
      cone(V3(X(0.29f), 1.12f, 0), V3(X(0.36f), 0.87f, 0), 0.045f, 0.033f, 0.02f);  // forearm
      SdfPrimitive palm;                                                           // palm faces the thigh
      palm.kind = SdfPrimitive::RoundBox;
      palm.a = V3(X(0.37f), 0.80f, 0);
      palm.b = V3(0.013f, 0.05f, 0.045f);
      palm.ra = 0.01f;
      palm.blend = 0.02f;
      s.parts.push_back(palm);
      for (int f = 0; f < 4; ++f) {  // fingers: 1.5 cm thick, 2 cm pitch -> 5 mm gaps
        const float z = -0.03f + 0.02f * f;
        cone(V3(X(0.37f), 0.76f, z), V3(X(0.37f), 0.68f + 0.01f * std::abs(f - 1.5f), z), 0.0075f, 0.007f, 0.004f);
      }
      cone(V3(X(0.375f), 0.80f, 0.045f), V3(X(0.385f), 0.745f, 0.07f), 0.009f, 0.008f, 0.006f);  // thumb
      cone(V3(X(0.09f), 0.90f, 0), V3(X(0.11f), 0.50f, 0), 0.085f, 0.055f, k);      // thigh
      cone(V3(X(0.11f), 0.50f, 0), V3(X(0.12f), 0.10f, 0), 0.055f, 0.037f, 0.02f);  // shin
      cone(V3(X(0.12f), 0.06f, -0.03f), V3(X(0.12f), 0.035f, 0.14f), 0.04f, 0.03f, 0.03f);  // foot
    }
  } else {
    SPA_THROW("make_analytic_shape: unknown shape '{}'; valid: sphere, torus, two_spheres, mannequin", name);
  }
  return s;
}

Mesh mesh_analytic_shape(const AnalyticShape& shape, double h) {
  SPA_CHECK(h > 0, "mesh_analytic_shape: voxel size {} must be positive", h);
  const Eigen::AlignedBox3f box = shape.box();
  const V3 lo = box.min().array() - float(3 * h), hi = box.max().array() + float(3 * h);
  std::array<int, 3> dims;
  for (int d = 0; d < 3; ++d) dims[d] = static_cast<int>(std::ceil((hi[d] - lo[d]) / h)) + 1;
  const int64_t sj = dims[2], si = int64_t(dims[1]) * dims[2];
  std::vector<float> grid(size_t(si) * dims[0], 0.05f);
  // Each primitive only touches its own (blend-expanded) box, so the cost follows the surface.
  for (const auto& s : shape.parts) {
    V3 plo, phi;
    bounds(s, &plo, &phi);
    const float m = s.blend + float(3 * h);
    int b[3], e[3];
    for (int d = 0; d < 3; ++d) {
      b[d] = std::max(0, static_cast<int>(std::floor((plo[d] - m - lo[d]) / h)));
      e[d] = std::min(dims[d] - 1, static_cast<int>(std::ceil((phi[d] + m - lo[d]) / h)));
    }
    at::parallel_for(b[0], e[0] + 1, 1, [&](int64_t i0, int64_t i1) {
      for (int64_t i = i0; i < i1; ++i)
        for (int j = b[1]; j <= e[1]; ++j)
          for (int k = b[2]; k <= e[2]; ++k) {
            const V3 p(lo[0] + float(i * h), lo[1] + float(j * h), lo[2] + float(k * h));
            float& g = grid[i * si + j * sj + k];
            g = smooth_min(g, s.distance(p), s.blend);
          }
    });
  }
  mesh::GridView view;
  view.data = grid.data();
  view.dims = dims;
  view.stride_i = si;
  view.stride_j = sj;
  view.origin = {lo[0], lo[1], lo[2]};
  view.h = h;
  Mesh m;
  mesh::marching_cubes(view, 0.f, &m.vertices, &m.faces);
  m.normals = per_vertex_normals(m.vertices, m.faces);
  return m;
}

void sample_mesh_surface(const Mesh& mesh, int64_t n, uint64_t seed, MatX3f* points, MatX3f* normals) {
  geometry::SurfaceSamples s = geometry::sample_surface(mesh, n, seed, geometry::SampleStream::Mt64StdReal);
  *points = std::move(s.points);
  *normals = std::move(s.normals);
}

}  // namespace spa::synth
