// The stretch fill on hand-made sheets: a sheet pulled to three times its width gets points across
// the gap and nowhere else; two strips on different bones pulled apart (two fingers spreading) do
// not; a thin shell's two sides are never joined.
#include <gtest/gtest.h>

#include "spa/core/error.h"
#include "spa/geometry/knn.h"
#include "spa/pipeline/composite_avatar.h"
#include "spa/pipeline/stretch_fill.h"

using namespace spa;
using namespace spa::pipeline;

namespace {

constexpr float kStep = 0.01f;  // rest spacing of the grids, metres

// A (nx x ny) grid at height z, normals (0,0,nz), spacing kStep, starting at x0.
void add_grid(int nx, int ny, float x0, float z, float nz, MatX3f* p, MatX3f* n) {
  const int64_t start = p->rows();
  p->conservativeResize(start + int64_t(nx) * ny, 3);
  n->conservativeResize(start + int64_t(nx) * ny, 3);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const int64_t r = start + int64_t(i) * ny + j;
      p->row(r) << x0 + i * kStep, j * kStep, z;
      n->row(r) << 0, 0, nz;
    }
}

PosedComposite posed_from(const MatX3f& points, const MatX3f& normals) {
  PosedComposite p;
  p.points = points;
  p.normals = normals;
  p.labels = VecXi::Zero(points.rows());
  p.colors = MatX3f::Constant(points.rows(), 3, 0.5f);
  return p;
}

MatXf one_bone(int64_t n, int bones, int bone) {
  MatXf w = MatXf::Zero(n, bones);
  w.col(bone).setOnes();
  return w;
}

// The largest distance from a point of the segment [x0, x1] x [0, y1] (at z) to the nearest point.
float widest_gap(const MatX3f& points, float x0, float x1, float y1, float z) {
  const geometry::KdTree tree(points);
  float worst = 0;
  for (float x = x0; x <= x1; x += 0.002f)
    for (float y = 0; y <= y1; y += 0.002f) {
      const float q[3] = {x, y, z};
      float d2 = 0;
      tree.nearest(q, &d2);
      worst = std::max(worst, std::sqrt(d2));
    }
  return worst;
}

TEST(StretchFill, ASheetPulledApartGetsPointsInTheGapOnly) {
  MatX3f rest(0, 3), normals(0, 3);
  add_grid(20, 10, 0, 0, 1, &rest, &normals);
  const StretchFillOptions o;
  const StretchGraph g = stretch_graph(rest, normals, o);
  EXPECT_NEAR(g.spacing, kStep, 1e-6);
  // Posed: columns 10..19 stretched to three times their spacing (x' = 0.09 + 3 (x - 0.09)).
  MatX3f posed_points = rest;
  for (int64_t r = 0; r < rest.rows(); ++r)
    if (rest(r, 0) > 0.095f) posed_points(r, 0) = 0.09f + 3 * (rest(r, 0) - 0.09f);
  PosedComposite posed = posed_from(posed_points, normals);
  const float before = widest_gap(posed.points, 0.10f, 0.35f, 0.09f, 0);
  const StretchFillStats st = fill_stretched_gaps(g, one_bone(rest.rows(), 3, 1), o, &posed);
  ASSERT_GT(st.added_points, 0);
  EXPECT_EQ(posed.points.rows(), rest.rows() + st.added_points);
  EXPECT_EQ(posed.normals.rows(), posed.points.rows());
  EXPECT_EQ(posed.colors.rows(), posed.points.rows());
  EXPECT_EQ(posed.labels.rows(), posed.points.rows());
  for (int64_t r = rest.rows(); r < posed.points.rows(); ++r) {
    EXPECT_NEAR(posed.points(r, 2), 0, 1e-6);               // on the sheet
    EXPECT_GT(posed.points(r, 0), 0.085f);                  // in the stretched half only
    EXPECT_NEAR(posed.normals.row(r).norm(), 1, 1e-5);
    EXPECT_NEAR(posed.normals(r, 2), 1, 1e-5);
    EXPECT_NEAR(posed.colors(r, 1), 0.5f, 1e-6);
  }
  // The stretched half's holes: 1.5 cm across before (half of 3 cm columns), at most a spacing after.
  EXPECT_GT(before, 1.4f * kStep);
  EXPECT_LT(widest_gap(posed.points, 0.10f, 0.35f, 0.09f, 0), 0.8f * kStep);
  // The same points unstretched get nothing.
  PosedComposite still = posed_from(rest, normals);
  EXPECT_EQ(fill_stretched_gaps(g, one_bone(rest.rows(), 3, 1), o, &still).added_points, 0);
  EXPECT_EQ(still.points.rows(), rest.rows());
}

TEST(StretchFill, StripsOnDifferentBonesPulledApartStayApart) {
  // Two strips a spacing apart at rest, each on its own bone (two fingers), then spread to 5 cm.
  MatX3f rest(0, 3), normals(0, 3);
  add_grid(3, 10, 0, 0, 1, &rest, &normals);
  add_grid(3, 10, 0.03f, 0, 1, &rest, &normals);
  const StretchFillOptions o;
  const StretchGraph g = stretch_graph(rest, normals, o);
  MatX3f spread = rest;
  for (int64_t r = 30; r < 60; ++r) spread(r, 0) += 0.03f;
  MatXf w = one_bone(60, 2, 0);
  for (int64_t r = 30; r < 60; ++r) w.row(r) << 0, 1;
  PosedComposite fingers = posed_from(spread, normals);
  EXPECT_EQ(fill_stretched_gaps(g, w, o, &fingers).added_points, 0);
  // One sheet (the same weights) pulled the same way is a stretch and gets filled.
  PosedComposite sheet = posed_from(spread, normals);
  EXPECT_GT(fill_stretched_gaps(g, one_bone(60, 2, 0), o, &sheet).added_points, 0);
  // Where the posed normals disagree (the strips folded against each other), nothing either.
  MatX3f folded = normals;
  for (int64_t r = 30; r < 60; ++r) folded.row(r) << 1, 0, 0;
  PosedComposite fold = posed_from(spread, folded);
  EXPECT_EQ(fill_stretched_gaps(g, one_bone(60, 2, 0), o, &fold).added_points, 0);
}

TEST(StretchFill, AThinShellsTwoSidesAreNotJoined) {
  // A 3 mm shell: the outer side faces +z, the inner side -z; stretched in x, both sides filled,
  // each with its own normals and height.
  MatX3f rest(0, 3), normals(0, 3);
  add_grid(10, 10, 0, 0, 1, &rest, &normals);
  add_grid(10, 10, 0, -0.003f, -1, &rest, &normals);
  const StretchFillOptions o;
  const StretchGraph g = stretch_graph(rest, normals, o);
  for (size_t e = 0; e < g.a.size(); ++e) EXPECT_EQ(g.a[e] < 100, g.b[e] < 100) << "edge " << g.a[e] << "-" << g.b[e];
  MatX3f stretched = rest;
  stretched.col(0) *= 3;
  PosedComposite posed = posed_from(stretched, normals);
  ASSERT_GT(fill_stretched_gaps(g, one_bone(200, 1, 0), o, &posed).added_points, 0);
  for (int64_t r = 200; r < posed.points.rows(); ++r) {
    const bool outer = posed.normals(r, 2) > 0;
    EXPECT_NEAR(posed.points(r, 2), outer ? 0.f : -0.003f, 1e-6) << r;
    EXPECT_NEAR(std::abs(posed.normals(r, 2)), 1, 1e-5) << r;
  }
}

TEST(StretchFill, MismatchedSizesAreNamed) {
  MatX3f rest(0, 3), normals(0, 3);
  add_grid(4, 4, 0, 0, 1, &rest, &normals);
  const StretchGraph g = stretch_graph(rest, normals, {});
  PosedComposite posed = posed_from(rest, normals);
  try {
    fill_stretched_gaps(g, one_bone(15, 2, 0), {}, &posed);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("15 rows of skinning weights for 16 points"), std::string::npos) << e.what();
  }
  EXPECT_THROW(stretch_graph(rest, MatX3f::Zero(3, 3), {}), Error);
  PosedComposite fewer = posed_from(rest.topRows(8), normals.topRows(8));
  EXPECT_THROW(fill_stretched_gaps(g, one_bone(8, 2, 0), {}, &fewer), Error);  // a graph of 16 points
}

}  // namespace
