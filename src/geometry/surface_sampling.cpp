#include "spa/geometry/surface_sampling.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <random>

#include "spa/core/error.h"
#include "spa/core/rng.h"
#include "spa/geometry/knn.h"

namespace spa::geometry {
namespace {

// Area of face f in double arithmetic (SampleOptions::double_areas).
double face_area_double(const Mesh& m, Eigen::Index f) {
  const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)).cast<double>().transpose();
  const Eigen::Vector3d e1 = m.vertices.row(m.faces(f, 1)).cast<double>().transpose() - a;
  const Eigen::Vector3d e2 = m.vertices.row(m.faces(f, 2)).cast<double>().transpose() - a;
  const double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2], z = e1[0] * e2[1] - e1[1] * e2[0];
  return 0.5 * std::sqrt(x * x + y * y + z * z);
}

// Validates the mesh and returns the cumulative face areas (double, for exact CDF arithmetic),
// each times face_weights[f] when given; *face_mass (when given) gets each face's own term.
std::vector<double> area_cdf(const Mesh& mesh, const char* who, const std::vector<float>* face_weights = nullptr,
                             bool double_areas = false, std::vector<double>* face_mass = nullptr) {
  SPA_CHECK(mesh.num_faces() > 0 && mesh.num_vertices() > 0,
            "{}: the mesh is empty ({} vertices, {} faces); sampling needs triangles", who, mesh.num_vertices(),
            mesh.num_faces());
  validate_mesh(mesh, who);
  const VecXf areas = face_areas(mesh.vertices, mesh.faces);
  const bool weighted = face_weights && !face_weights->empty();
  if (weighted)
    SPA_CHECK(static_cast<Eigen::Index>(face_weights->size()) == areas.size(), "{}: {} face weights for {} faces", who,
              face_weights->size(), areas.size());
  std::vector<double> cdf(static_cast<size_t>(areas.size()));
  if (face_mass) face_mass->resize(cdf.size());
  double total = 0;
  for (Eigen::Index f = 0; f < areas.size(); ++f) {
    double a = double_areas ? face_area_double(mesh, f) : areas[f];
    if (weighted) {
      const float w = (*face_weights)[static_cast<size_t>(f)];
      SPA_CHECK(std::isfinite(w) && w >= 0, "{}: face weight {} of face {} is not finite and >= 0", who, w, f);
      a *= w;
    }
    if (face_mass) (*face_mass)[static_cast<size_t>(f)] = a;
    cdf[static_cast<size_t>(f)] = (total += a);
  }
  SPA_CHECK(total > 0 && std::isfinite(total), "{}: the mesh has total area {} (all faces degenerate)", who, total);
  return cdf;
}

// n i.i.d. (face, barycentric) pairs, area-weighted, from spa::Rng.
void draw(const std::vector<double>& cdf, int64_t n, Rng& rng, SurfaceSamples& s) {
  const double total = cdf.back();
  s.face_ids.resize(n);
  s.barycentrics.resize(n, 3);
  for (int64_t i = 0; i < n; ++i) {
    const double u = rng.uniform() * total;
    auto it = std::upper_bound(cdf.begin(), cdf.end(), u);
    if (it == cdf.end()) --it;
    s.face_ids[i] = static_cast<int32_t>(it - cdf.begin());
    // Uniform point in a triangle: (1 - sqrt(r1), sqrt(r1) (1 - r2), sqrt(r1) r2).
    const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
    const float b1 = static_cast<float>(r1 * (1 - r2)), b2 = static_cast<float>(r1 * r2);
    s.barycentrics.row(i) << 1.0f - b1 - b2, b1, b2;
  }
}

// The same pairs from std::mt19937_64 (the streams eval and the mesh benchmarks were recorded
// with). Mt64: 53-bit uniforms, upper bound, zero-area faces skipped, positions in double (set
// here; evaluate_samples is not called for them). Mt64StdReal: std::uniform_real_distribution,
// lower bound, positions as float(1 - r1) a + float(r1 (1 - r2)) b + float(r1 r2) c.
void draw_mt(const Mesh& mesh, const std::vector<double>& cdf, const std::vector<double>& mass, int64_t n,
             uint64_t seed, SampleStream stream, SurfaceSamples& s, MatX3f* points) {
  const MatX3f& V = mesh.vertices;
  const MatX3i& F = mesh.faces;
  const int64_t nf = F.rows();
  const double total = cdf.back();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  auto uniform = [&] {
    // Uniform double in [0, 1) from the top 53 bits: the same stream on every standard library.
    return stream == SampleStream::Mt64 ? static_cast<double>(rng() >> 11) * 0x1.0p-53 : U(rng);
  };
  s.face_ids.resize(n);
  s.barycentrics.resize(n, 3);
  points->resize(n, 3);
  for (int64_t i = 0; i < n; ++i) {
    const double r = uniform() * total;
    int64_t f;
    if (stream == SampleStream::Mt64) {
      f = std::min<int64_t>(std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin(), nf - 1);
      while (mass[f] <= 0 && f > 0) --f;  // r fell on a zero-area face's (empty) interval edge
    } else {
      f = std::min<int64_t>(nf - 1, std::lower_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    }
    // Uniform on the triangle: sqrt trick (Osada et al. 2002).
    const double r1 = std::sqrt(uniform()), r2 = uniform();
    s.face_ids[i] = static_cast<int32_t>(f);
    const Eigen::Vector3f a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    if (stream == SampleStream::Mt64) {
      const double wa = 1 - r1, wb = r1 * (1 - r2), wc = r1 * r2;
      const Eigen::Vector3d p = wa * a.cast<double>() + wb * b.cast<double>() + wc * c.cast<double>();
      points->row(i) = p.cast<float>().transpose();
      s.barycentrics.row(i) << static_cast<float>(wa), static_cast<float>(wb), static_cast<float>(wc);
    } else {
      const float wa = float(1 - r1), wb = float(r1 * (1 - r2)), wc = float(r1 * r2);
      points->row(i) = wa * a + wb * b + wc * c;
      s.barycentrics.row(i) << wa, wb, wc;
    }
  }
}

}  // namespace

Eigen::Vector3f sample_texture(const Image& tex, float u, float v) {
  SPA_CHECK(!tex.empty() && tex.width > 0 && tex.height > 0, "sample_texture: empty texture");
  const float x = std::clamp(u, 0.0f, 1.0f) * tex.width - 0.5f;
  const float y = (1.0f - std::clamp(v, 0.0f, 1.0f)) * tex.height - 0.5f;
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, tex.width - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, tex.height - 1);
  const int x1 = std::min(x0 + 1, tex.width - 1), y1 = std::min(y0 + 1, tex.height - 1);
  const float fx = std::clamp(x - x0, 0.0f, 1.0f), fy = std::clamp(y - y0, 0.0f, 1.0f);
  Eigen::Vector3f out;
  for (int c = 0; c < 3; ++c) {
    const int ch = tex.channels >= 3 ? c : 0;
    const float a = tex.at(x0, y0)[ch], b = tex.at(x1, y0)[ch], d = tex.at(x0, y1)[ch], e = tex.at(x1, y1)[ch];
    out[c] = ((a * (1 - fx) + b * fx) * (1 - fy) + (d * (1 - fx) + e * fx) * fy) / 255.0f;
  }
  return out;
}

void evaluate_samples(const Mesh& mesh, SurfaceSamples& s) {
  const int64_t n = s.face_ids.size();
  SPA_CHECK(s.barycentrics.rows() == n, "evaluate_samples: {} face ids but {} barycentrics", n, s.barycentrics.rows());
  const MatX3f fn = per_face_normals(mesh.vertices, mesh.faces);
  const bool textured = mesh.has_uvs() && !mesh.texture.empty();
  const bool per_corner_uv = mesh.face_uvs.rows() == mesh.num_faces() && mesh.face_uvs.rows() > 0;
  if (textured && !per_corner_uv)
    SPA_CHECK(mesh.uvs.rows() == mesh.num_vertices(), "evaluate_samples: mesh has {} uvs for {} vertices and no face_uvs",
              mesh.uvs.rows(), mesh.num_vertices());
  const bool colored = textured || mesh.has_colors();
  s.points.resize(n, 3);
  s.normals.resize(n, 3);
  s.colors.resize(colored ? n : 0, 3);
  for (int64_t i = 0; i < n; ++i) {
    const int f = s.face_ids[i];
    SPA_CHECK(f >= 0 && f < mesh.num_faces(), "evaluate_samples: face id {} out of range [0, {})", f, mesh.num_faces());
    const Eigen::Vector3f b = s.barycentrics.row(i).transpose();
    Eigen::Vector3f p = Eigen::Vector3f::Zero();
    for (int k = 0; k < 3; ++k) p += b[k] * mesh.vertices.row(mesh.faces(f, k)).transpose();
    s.points.row(i) = p.transpose();
    s.normals.row(i) = fn.row(f);
    if (textured) {
      Eigen::Vector2f uv = Eigen::Vector2f::Zero();
      for (int k = 0; k < 3; ++k) {
        const int t = per_corner_uv ? mesh.face_uvs(f, k) : mesh.faces(f, k);
        SPA_CHECK(t >= 0 && t < mesh.uvs.rows(), "evaluate_samples: uv index {} out of range [0, {})", t, mesh.uvs.rows());
        uv += b[k] * mesh.uvs.row(t).transpose();
      }
      s.colors.row(i) = sample_texture(mesh.texture, uv[0], uv[1]).transpose();
    } else if (colored) {
      Eigen::Vector3f c = Eigen::Vector3f::Zero();
      for (int k = 0; k < 3; ++k) c += b[k] * mesh.colors.row(mesh.faces(f, k)).cast<float>().transpose();
      s.colors.row(i) = (c / 255.0f).transpose();
    }
  }
}

SurfaceSamples sample_surface(const Mesh& mesh, int64_t n, uint64_t seed, const SampleOptions& o) {
  SPA_CHECK(n >= 0, "sample_surface: n = {} must be non-negative", n);
  std::vector<double> mass;
  const std::vector<double> cdf = area_cdf(mesh, "sample_surface", &o.face_weights, o.double_areas, &mass);
  SurfaceSamples s;
  if (o.stream == SampleStream::Spa) {
    Rng rng(seed, 1);
    draw(cdf, n, rng, s);
    evaluate_samples(mesh, s);
  } else {
    MatX3f points;
    draw_mt(mesh, cdf, mass, n, seed, o.stream, s, &points);
    evaluate_samples(mesh, s);  // normals and colours
    s.points = std::move(points);
  }
  return s;
}

SurfaceSamples sample_surface_even(const Mesh& mesh, int64_t n, uint64_t seed, const EvenSamplingOptions& opt) {
  SPA_CHECK(n >= 0, "sample_surface_even: n = {} must be non-negative", n);
  SPA_CHECK(opt.oversample >= 1, "sample_surface_even: oversample = {} must be >= 1", opt.oversample);
  const std::vector<double> cdf = area_cdf(mesh, "sample_surface_even");
  Rng rng(seed, 2);
  SurfaceSamples cand;
  const int64_t m = n * opt.oversample;
  draw(cdf, m, rng, cand);
  evaluate_samples(mesh, cand);
  if (m == n) return cand;  // includes n == 0
  // Yuksel 2015, eq. (1)-(3) for a 2-manifold: r_max for n samples on area A, weight
  // (1 - d / 2 r_max)^8 with d clamped below at 2 r_min.
  const double area = cdf.back();
  const double r_max = std::sqrt(area / (2.0 * std::sqrt(3.0) * static_cast<double>(n)));
  const double r_min = r_max * (1.0 - std::pow(static_cast<double>(n) / static_cast<double>(m), 1.5)) * 0.65;
  const float r2 = static_cast<float>(4 * r_max * r_max);
  const KdTree tree(cand.points);
  std::vector<std::vector<std::pair<int64_t, float>>> nbrs(static_cast<size_t>(m));
  std::vector<double> weight(static_cast<size_t>(m), 0.0);
  auto w_of = [&](float d2) {
    const double d = std::max(std::sqrt(static_cast<double>(d2)), 2 * r_min);
    return std::pow(1.0 - d / (2 * r_max), 8);
  };
  for (int64_t i = 0; i < m; ++i) {
    // Unsorted (the tree's order): the weights are summed in this order.
    const auto found = tree.radius(cand.points.row(i).data(), r2, /*sorted=*/false);
    auto& list = nbrs[static_cast<size_t>(i)];
    for (const auto& [j, d2] : found)
      if (j != i) {
        list.emplace_back(j, d2);
        weight[static_cast<size_t>(i)] += w_of(d2);
      }
  }
  // Max-heap with lazy deletion; ties broken by index so the result is deterministic.
  using Entry = std::pair<double, int64_t>;
  std::priority_queue<Entry> heap;
  for (int64_t i = 0; i < m; ++i) heap.emplace(weight[static_cast<size_t>(i)], -i);
  std::vector<char> removed(static_cast<size_t>(m), 0);
  int64_t remaining = m;
  while (remaining > n) {
    const auto [w, negi] = heap.top();
    heap.pop();
    const size_t i = static_cast<size_t>(-negi);
    if (removed[i] || w != weight[i]) continue;  // stale entry
    removed[i] = 1;
    --remaining;
    for (const auto& [j, d2] : nbrs[i]) {
      if (removed[j]) continue;
      weight[j] -= w_of(d2);
      heap.emplace(weight[j], -j);
    }
  }
  SurfaceSamples s;
  s.face_ids.resize(n);
  s.barycentrics.resize(n, 3);
  int64_t k = 0;
  for (int64_t i = 0; i < m; ++i)
    if (!removed[static_cast<size_t>(i)]) {
      s.face_ids[k] = cand.face_ids[i];
      s.barycentrics.row(k) = cand.barycentrics.row(i);
      ++k;
    }
  SPA_CHECK(k == n, "sample_surface_even: kept {} samples, expected {}", k, n);
  evaluate_samples(mesh, s);
  return s;
}

}  // namespace spa::geometry
