#include <gtest/gtest.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/core/rng.h"
#include "spa/geometry/surface_sampling.h"
#include "test_util.h"

namespace spa::geometry {
namespace {

// A w x h grid in the z = 0 plane with jittered vertices: faces of many different areas.
Mesh jittered_grid(int w, int h, uint64_t seed) {
  Rng rng(seed);
  Mesh m;
  m.vertices.resize((w + 1) * (h + 1), 3);
  for (int y = 0; y <= h; ++y)
    for (int x = 0; x <= w; ++x) {
      const bool border = x == 0 || y == 0 || x == w || y == h;
      const float jx = border ? 0 : static_cast<float>(rng.uniform(-0.35, 0.35));
      const float jy = border ? 0 : static_cast<float>(rng.uniform(-0.35, 0.35));
      m.vertices.row(y * (w + 1) + x) << (x + jx) / w, (y + jy) / h, 0.0f;
    }
  m.faces.resize(2 * w * h, 3);
  int f = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int a = y * (w + 1) + x, b = a + 1, c = a + w + 1, d = c + 1;
      m.faces.row(f++) << a, b, d;
      m.faces.row(f++) << a, d, c;
    }
  return m;
}

// Pearson chi-square of counts against expected probabilities.
double chi_square(const std::vector<double>& counts, const std::vector<double>& prob, double n) {
  double chi = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    const double e = n * prob[i];
    chi += (counts[i] - e) * (counts[i] - e) / e;
  }
  return chi;
}

TEST(Sampling, AreaWeightedChiSquareOnFaceAreas) {
  const Mesh m = jittered_grid(8, 8, 3);  // 128 faces, areas vary by ~2x
  const VecXf areas = face_areas(m.vertices, m.faces);
  const double total = areas.cast<double>().sum();
  std::vector<double> prob(areas.size());
  for (Eigen::Index f = 0; f < areas.size(); ++f) prob[f] = areas[f] / total;
  const int64_t n = 200000;
  const SurfaceSamples s = sample_surface(m, n, 42);
  ASSERT_EQ(s.size(), n);
  std::vector<double> counts(areas.size(), 0);
  for (int64_t i = 0; i < n; ++i) counts[s.face_ids[i]] += 1;
  const double df = static_cast<double>(areas.size() - 1);
  const double chi = chi_square(counts, prob, n);
  // Mean df, sd sqrt(2 df): 5 sd is a false-alarm rate far below 1e-4.
  EXPECT_LT(chi, df + 5 * std::sqrt(2 * df)) << "face counts are not proportional to face areas";
  // The same statistic for equal per-face probability must fail: the test can detect bias.
  std::vector<double> uniform(areas.size(), 1.0 / areas.size());
  EXPECT_GT(chi_square(counts, uniform, n), df + 5 * std::sqrt(2 * df));
}

// Part-aware budgets: face f drawn with probability area_f x w_f / sum; plain area weighting
// with no weights (same samples as the unweighted overload); bad weights are clear errors.
TEST(Sampling, FaceWeightsScaleEachFacesShare) {
  const Mesh m = jittered_grid(8, 8, 3);
  const VecXf areas = face_areas(m.vertices, m.faces);
  std::vector<float> w(static_cast<size_t>(areas.size()), 1.0f);
  for (size_t f = 0; f < w.size(); f += 4) w[f] = 4.0f;  // every 4th face 4x denser
  w[1] = 0.0f;                                            // and one face never drawn
  double total = 0;
  std::vector<double> prob(areas.size());
  for (Eigen::Index f = 0; f < areas.size(); ++f) total += areas[f] * w[static_cast<size_t>(f)];
  for (Eigen::Index f = 0; f < areas.size(); ++f) prob[f] = areas[f] * w[static_cast<size_t>(f)] / total;
  const int64_t n = 200000;
  const SurfaceSamples s = sample_surface(m, n, 42, w);
  std::vector<double> counts(areas.size(), 0);
  for (int64_t i = 0; i < n; ++i) counts[s.face_ids[i]] += 1;
  EXPECT_EQ(counts[1], 0);
  prob.erase(prob.begin() + 1);
  counts.erase(counts.begin() + 1);
  const double df = static_cast<double>(prob.size() - 1);
  EXPECT_LT(chi_square(counts, prob, n), df + 5 * std::sqrt(2 * df)) << "counts do not follow area x weight";
  // Area alone must fail the same statistic: the weights did something.
  std::vector<double> by_area;
  for (Eigen::Index f = 0; f < areas.size(); ++f)
    if (f != 1) by_area.push_back(areas[f] / areas.cast<double>().sum());
  EXPECT_GT(chi_square(counts, by_area, n), df + 5 * std::sqrt(2 * df));
  // No weights: exactly the unweighted sampler.
  EXPECT_EQ(sample_surface(m, 1000, 7, {}).points, sample_surface(m, 1000, 7).points);
  EXPECT_THROW(sample_surface(m, 10, 1, std::vector<float>(3, 1.0f)), Error);
  std::vector<float> bad(w);
  bad[5] = -1.0f;
  EXPECT_THROW(sample_surface(m, 10, 1, bad), Error);
}

TEST(Sampling, UniformInsideEachTriangle) {
  // One triangle split into its 4 midpoint sub-triangles (equal areas): counts must be equal.
  Mesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 2, 0, 0, 0.3f, 1.5f, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const int64_t n = 100000;
  const SurfaceSamples s = sample_surface(m, n, 7);
  std::vector<double> counts(4, 0);
  for (int64_t i = 0; i < n; ++i) {
    const auto b = s.barycentrics.row(i);
    EXPECT_NEAR(b.sum(), 1.0f, 1e-5f);
    ASSERT_GE(b.minCoeff(), -1e-6f);
    const int sub = b[0] > 0.5f ? 0 : b[1] > 0.5f ? 1 : b[2] > 0.5f ? 2 : 3;
    counts[sub] += 1;
    // The point is the barycentric combination of the corners.
    const Eigen::RowVector3f p = b[0] * m.vertices.row(0) + b[1] * m.vertices.row(1) + b[2] * m.vertices.row(2);
    ASSERT_LT((p - s.points.row(i)).norm(), 1e-5f);
  }
  EXPECT_LT(chi_square(counts, {0.25, 0.25, 0.25, 0.25}, n), 3 + 5 * std::sqrt(6.0));
  // Face normal of a CCW triangle in z = 0 is +z.
  EXPECT_NEAR(s.normals(0, 2), 1.0f, 1e-6f);
}

TEST(Sampling, DeterministicUnderSeed) {
  const Mesh m = jittered_grid(4, 4, 1);
  const SurfaceSamples a = sample_surface(m, 1000, 5), b = sample_surface(m, 1000, 5), c = sample_surface(m, 1000, 6);
  EXPECT_TRUE(a.points == b.points);
  EXPECT_TRUE(a.face_ids == b.face_ids);
  EXPECT_FALSE(a.points == c.points);
  const SurfaceSamples e1 = sample_surface_even(m, 300, 5), e2 = sample_surface_even(m, 300, 5);
  EXPECT_TRUE(e1.points == e2.points);
}

TEST(Sampling, EvenSamplingExactCountAndSpacing) {
  const Mesh m = jittered_grid(10, 10, 2);
  for (int64_t n : {0, 1, 17, 500, 2000}) {
    const SurfaceSamples s = sample_surface_even(m, n, 9);
    ASSERT_EQ(s.size(), n);
    ASSERT_EQ(s.face_ids.size(), n);
    ASSERT_EQ(s.normals.rows(), n);
  }
  // Blue noise: the smallest nearest-neighbour distance is far larger than for i.i.d. samples.
  auto min_nn = [](const MatX3f& p) {
    double best = 1e9;
    for (Eigen::Index i = 0; i < p.rows(); ++i)
      for (Eigen::Index j = i + 1; j < p.rows(); ++j) best = std::min(best, static_cast<double>((p.row(i) - p.row(j)).norm()));
    return best;
  };
  const int64_t n = 1000;
  const double even = min_nn(sample_surface_even(m, n, 1).points), iid = min_nn(sample_surface(m, n, 1).points);
  const double r_max = std::sqrt(1.0 / (2 * std::sqrt(3.0) * n));  // densest packing spacing / 2
  EXPECT_GT(even, 0.5 * r_max) << "even samples cluster";
  EXPECT_GT(even, 5 * iid);
}

TEST(Sampling, TextureColoursBilinearAtInterpolatedUv) {
  // Unit square with uvs = xy; texture 4x1 with a red ramp: bilinear gives a linear ramp inside.
  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  m.uvs = m.vertices.leftCols<2>();
  m.texture = Image(4, 1, 3);
  for (int x = 0; x < 4; ++x) m.texture.at(x, 0)[0] = static_cast<uint8_t>(40 + 60 * x), m.texture.at(x, 0)[2] = 200;
  const SurfaceSamples s = sample_surface(m, 2000, 3);
  ASSERT_EQ(s.colors.rows(), 2000);
  for (int64_t i = 0; i < s.size(); ++i) {
    const float u = s.points(i, 0);
    const float px = std::clamp(u * 4 - 0.5f, 0.0f, 3.0f);  // texel centres at (x + 0.5) / 4
    ASSERT_NEAR(s.colors(i, 0), (40 + 60 * px) / 255.0f, 1e-4f) << "u = " << u;
    ASSERT_NEAR(s.colors(i, 2), 200 / 255.0f, 1e-5f);
  }
  // Per-corner uvs (face_uvs) are honoured: mirror u through a separate uv table.
  m.face_uvs = m.faces;
  for (int r = 0; r < 4; ++r) m.uvs(r, 0) = 1 - m.uvs(r, 0);
  const SurfaceSamples t = sample_surface(m, 200, 3);
  for (int64_t i = 0; i < t.size(); ++i) {
    const float px = std::clamp((1 - t.points(i, 0)) * 4 - 0.5f, 0.0f, 3.0f);
    ASSERT_NEAR(t.colors(i, 0), (40 + 60 * px) / 255.0f, 1e-4f);
  }
}

TEST(Sampling, VertexColoursInterpolated) {
  Mesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  m.colors.resize(3, 3);
  m.colors << 255, 0, 0, 0, 255, 0, 0, 0, 255;
  const SurfaceSamples s = sample_surface(m, 100, 1);
  for (int64_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(s.colors(i, k), s.barycentrics(i, k), 1e-5f);
  m.colors.resize(0, 3);
  EXPECT_EQ(sample_surface(m, 10, 1).colors.rows(), 0);  // no colour source: empty, not grey
}

TEST(Sampling, BadMeshesGiveClearErrors) {
  Mesh empty;
  try {
    sample_surface(empty, 10, 0);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos) << e.what();
  }
  Mesh m = jittered_grid(2, 2, 0);
  m.vertices(4, 1) = std::nanf("");
  try {
    sample_surface_even(m, 10, 0);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
  Mesh flat = jittered_grid(2, 2, 0);
  flat.vertices.col(1).setZero();  // every face degenerate
  EXPECT_THROW(sample_surface(flat, 10, 0), Error);
  EXPECT_THROW(sample_surface(jittered_grid(2, 2, 0), -1, 0), Error);
}

}  // namespace
}  // namespace spa::geometry
