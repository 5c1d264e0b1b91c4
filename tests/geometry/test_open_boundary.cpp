// Tests of geometry's open-boundary query (partial-scan-aware loss, issue #16). Expected values
// come from the geometry of hand-made meshes: a unit square plate (open on its four sides), the
// same plate cut along a seam with duplicated vertices, and a closed sphere.
#include <gtest/gtest.h>

#include "eval/shapes.h"
#include "spa/geometry/open_boundary.h"

using namespace spa;

namespace {
// The square [0,1]^2 at z = 0 as a 4 x 4 grid of quads; with `seam`, the vertices on x = 0.5
// are duplicated for the right half (a texture seam: same positions, other ids).
Mesh plate(bool seam) {
  const int n = 4;
  Mesh m;
  std::vector<Eigen::Vector3f> v;
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) v.emplace_back(float(i) / n, float(j) / n, 0.0f);
  std::vector<int> copy(static_cast<size_t>((n + 1) * (n + 1)), -1);
  if (seam)
    for (int j = 0; j <= n; ++j) {
      copy[static_cast<size_t>(id(n / 2, j))] = static_cast<int>(v.size());
      v.push_back(v[static_cast<size_t>(id(n / 2, j))]);
    }
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      auto at = [&](int a, int b) {
        const int k = id(a, b);
        return (seam && a == n / 2 && i >= n / 2) ? copy[static_cast<size_t>(k)] : k;
      };
      f.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      f.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  m.vertices.resize(static_cast<int64_t>(v.size()), 3);
  for (size_t k = 0; k < v.size(); ++k) m.vertices.row(static_cast<int64_t>(k)) = v[k].transpose();
  m.faces.resize(static_cast<int64_t>(f.size()), 3);
  for (size_t k = 0; k < f.size(); ++k) m.faces.row(static_cast<int64_t>(k)) = f[k].transpose();
  return m;
}

MatX3f rows(std::initializer_list<Eigen::Vector3f> ps) {
  MatX3f m(static_cast<int64_t>(ps.size()), 3);
  int64_t i = 0;
  for (const auto& p : ps) m.row(i++) = p.transpose();
  return m;
}
}  // namespace

TEST(OpenBoundary, PointsBeyondAPlatesEdgesAndNotAboveIt) {
  for (bool seam : {false, true}) {
    const Mesh m = plate(seam);
    const geometry::OpenBoundaryQuery q(m.vertices, m.faces);
    EXPECT_EQ(q.open_edges(), 16) << "seam " << seam;  // 4 per side; the seam is welded shut
    const MatX3f p = rows({
        {0.3f, 0.6f, 0.05f},   // above the plate: its closest point is inside
        {0.5f, 0.5f, -0.05f},  // below the seam: inside too
        {1.2f, 0.4f, 0.0f},    // beyond the right edge, in the plane: over the "hole"
        {0.4f, -0.1f, 0.1f},   // beyond the bottom edge and above it
        {-0.1f, -0.1f, 0.0f},  // beyond a corner (the closest point is a vertex)
        {1.0005f, 0.5f, 0.0f}, // just beyond the edge: nearer than min_distance
    });
    const auto out = q.beyond_boundary(p, 0.002f);
    EXPECT_EQ(std::vector<char>(out.begin(), out.end()), (std::vector<char>{0, 0, 1, 1, 1, 0})) << "seam " << seam;
    EXPECT_EQ(q.beyond_boundary(p, 0.0f)[5], 1) << "seam " << seam;
  }
}

TEST(OpenBoundary, ClosedMeshHasNoBoundaryAndWeldingMergesEqualPositions) {
  const Mesh s = spa::test::make_sphere(0.5f, {0, 0, 0}, 12, 24);
  const geometry::OpenBoundaryQuery q(s.vertices, s.faces);
  EXPECT_EQ(q.open_edges(), 0);
  const auto out = q.beyond_boundary(rows({{0, 0, 2}, {0.1f, 0, 0}, {0.6f, 0, 0}}), 0);
  EXPECT_EQ(std::vector<char>(out.begin(), out.end()), (std::vector<char>{0, 0, 0}));
  MatX3f v = rows({{0, 0, 0}, {1, 0, 0}, {0, 0, 0}, {1, 0, 1e-7f}});
  EXPECT_EQ(geometry::weld_by_position(v), (std::vector<int64_t>{0, 1, 0, 2}));
}
