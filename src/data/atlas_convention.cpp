#include "spa/data/atlas_convention.h"

#include <algorithm>
#include <cmath>

#include "spa/geometry/knn.h"
#include "spa/core/error.h"

namespace spa::data {
namespace {

enum class Reading { AsRead, Flipped, Mirrored, Bgr };

Eigen::Vector3f read_as(const Image& t, float u, float v, Reading r) {
  if (r == Reading::Flipped) v = 1.0f - v;
  if (r == Reading::Mirrored) u = 1.0f - u;
  Eigen::Vector3f c = nearest_texel(t, u, v);
  if (r == Reading::Bgr) std::swap(c[0], c[2]);
  return c;
}

}  // namespace

const AtlasReading& AtlasConventionReport::best() const {
  SPA_CHECK(!readings.empty(), "AtlasConventionReport: no readings");
  return *std::min_element(readings.begin(), readings.end(),
                           [](const AtlasReading& a, const AtlasReading& b) { return a.mean_error < b.mean_error; });
}

bool AtlasConventionReport::disagrees() const {
  if (compared == 0 || readings.empty()) return false;
  // Texture detail and vertex-colour blur leave a few percent even when the convention is right;
  // a wrong one moves whole garments and costs far more.
  const double used = as_read().mean_error, other = best().mean_error;
  return used > 0.04 && other < 0.5 * used;
}

Eigen::Vector3f nearest_texel(const Image& t, float u, float v) {
  SPA_CHECK(!t.empty() && t.width > 0 && t.height > 0, "nearest_texel: empty texture");
  u = std::clamp(u, 0.0f, 1.0f), v = std::clamp(v, 0.0f, 1.0f);
  const int x = std::clamp(static_cast<int>(std::lround(u * static_cast<float>(t.width - 1))), 0, t.width - 1);
  const int y = std::clamp(static_cast<int>(std::lround((1.0f - v) * static_cast<float>(t.height - 1))), 0, t.height - 1);
  const uint8_t* p = t.at(x, y);
  if (t.channels >= 3) return Eigen::Vector3f(p[0], p[1], p[2]) / 255.0f;
  return Eigen::Vector3f::Constant(p[0] / 255.0f);
}

AtlasConventionReport compare_atlas_with_vertex_colors(const Mesh& textured, const Mesh& colored, int max_vertices) {
  SPA_CHECK(textured.has_uvs() && !textured.texture.empty(), "compare_atlas_with_vertex_colors: the textured mesh has no uvs or texture");
  SPA_CHECK(textured.face_uvs.rows() == 0 && textured.uvs.rows() == textured.num_vertices(),
            "compare_atlas_with_vertex_colors: needs one uv per vertex (got {} uvs for {} vertices)", textured.uvs.rows(),
            textured.num_vertices());
  SPA_CHECK(colored.has_colors() && colored.num_vertices() > 0, "compare_atlas_with_vertex_colors: the other mesh has no vertex colours");
  SPA_CHECK(max_vertices > 0, "compare_atlas_with_vertex_colors: max_vertices = {} must be positive", max_vertices);
  const float diag = (colored.vertices.colwise().maxCoeff() - colored.vertices.colwise().minCoeff()).norm();
  const float tol2 = std::pow(1e-4f * std::max(diag, 1e-6f), 2.0f);
  geometry::KdTree tree(colored.vertices);
  const std::vector<std::pair<Reading, const char*>> readings = {
      {Reading::AsRead, "as read"}, {Reading::Flipped, "flipped top-bottom"},
      {Reading::Mirrored, "mirrored left-right"}, {Reading::Bgr, "BGR"}};
  std::vector<double> error(readings.size(), 0.0);
  AtlasConventionReport rep;
  const int64_t V = textured.num_vertices(), n = std::min<int64_t>(V, max_vertices);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t v = i * V / n;  // evenly spread over the vertex order
    float d2 = 0;
    const int64_t j = tree.nearest(textured.vertices.row(v).data(), &d2);
    if (d2 > tol2) continue;
    const Eigen::Vector3f want = colored.colors.row(j).cast<float>().transpose() / 255.0f;
    for (size_t r = 0; r < readings.size(); ++r)
      error[r] += (read_as(textured.texture, textured.uvs(v, 0), textured.uvs(v, 1), readings[r].first) - want)
                      .cwiseAbs()
                      .mean();
    ++rep.compared;
  }
  for (size_t r = 0; r < readings.size(); ++r)
    rep.readings.push_back({readings[r].second, rep.compared ? error[r] / rep.compared : 0.0});
  return rep;
}

}  // namespace spa::data
