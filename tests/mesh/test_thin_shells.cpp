// Thin garments (issue #21): a 3 mm sheet and a 3 mm fluted skirt on the 4 mm voxels of a whole
// body stay one closed, manifold piece close to the true surface; bodies without sheets are
// meshed exactly as before.
#include <gtest/gtest.h>

#include <limits>

#include "spa/core/error.h"
#include "spa/geometry/surface_distance.h"
#include "spa/synth/analytic_shapes.h"
#include "spa/mesh/mesh_checks.h"
#include "spa/mesh/mesher.h"
#include "spa/mesh/shell_thickening.h"
#include "spa/synth/thin_shells.h"

namespace spa::mesh {
using namespace spa::synth;  // the analytic test shapes and thin shells
using geometry::compare_surfaces;
using geometry::SurfaceDistance;
namespace {

struct Case {
  Mesh mesh;
  SurfaceDistance error;
  TopologyReport topology;
  MesherStats stats;
};

// Samples `n` oriented points on gt and meshes them at a 4 mm voxel (L/448 of a 1.8 m body).
Case mesh_samples(const Mesh& gt, int64_t n, double shell_voxels) {
  MatX3f p, q;
  sample_mesh_surface(gt, n, 5, &p, &q);
  MesherOptions o;
  o.voxel_size = 0.004;
  o.shell_voxels = shell_voxels;
  Case c;
  c.mesh = reconstruct_surface(p, q, o, &c.stats);
  c.topology = check_topology(c.mesh);
  c.error = compare_surfaces(c.mesh, gt, 100000);
  return c;
}

TEST(ThinShells, SheetThreeMillimetresThickStaysOneClosedPiece) {
  const Mesh gt = make_thin_sheet(0.3, 0.3, 0.003, 0.01);
  ASSERT_TRUE(check_topology(gt).watertight_outward()) << check_topology(gt).summary();
  const Case c = mesh_samples(gt, 40000, 2.5);
  EXPECT_GT(c.stats.thickened_points, 30000);
  EXPECT_NEAR(c.stats.thinnest_sheet, 0.003, 0.0005);
  EXPECT_TRUE(c.topology.watertight_outward()) << c.topology.summary();
  EXPECT_EQ(c.topology.components, 1) << c.topology.summary();
  EXPECT_LT(c.error.cd_mm, 1.5);
  EXPECT_GT(c.error.nc, 0.95);
  // Without thickening the two sides cancel: the sheet falls apart or disappears.
  const Case off = mesh_samples(gt, 40000, 0);
  EXPECT_TRUE(off.topology.components != 1 || off.error.cd_mm > 3 * c.error.cd_mm)
      << "off: " << off.topology.summary() << ", CD " << off.error.cd_mm << " mm";
}

TEST(ThinShells, FlutedSkirtStaysOneClosedPiece) {
  const Mesh gt = make_fluted_skirt();
  const TopologyReport g = check_topology(gt);
  ASSERT_TRUE(g.watertight_outward()) << g.summary();
  ASSERT_EQ(g.components, 1);
  const Case c = mesh_samples(gt, 45000, 2.5);
  EXPECT_TRUE(c.topology.watertight_outward()) << c.topology.summary();
  EXPECT_EQ(c.topology.components, 1) << c.topology.summary();
  EXPECT_LT(c.error.cd_mm, 2.1);  // Open3D depth 10 on the same points: 2.10 mm, and not closed (BENCHMARKS "mesh")
  const Case off = mesh_samples(gt, 45000, 0);
  EXPECT_TRUE(off.topology.components != 1 || off.error.cd_mm > 2 * c.error.cd_mm)
      << "off: " << off.topology.summary() << ", CD " << off.error.cd_mm << " mm";
}

TEST(ThinShells, SolidShapesAndGapsAreLeftAlone) {
  // The mannequin has fingers 5 mm apart (gaps, normals facing each other) and no sheet.
  const AnalyticShape shape = make_analytic_shape("mannequin");
  const Mesh gt = mesh_analytic_shape(shape, 0.004);
  MatX3f p, q;
  sample_mesh_surface(gt, 60000, 5, &p, &q);
  MesherStats on, off;
  MesherOptions o;
  const Mesh a = reconstruct_surface(p, q, o, &on);
  o.shell_voxels = 0;
  const Mesh b = reconstruct_surface(p, q, o, &off);
  EXPECT_EQ(on.thickened_points, 0) << "thinnest 'sheet' " << on.thinnest_sheet * 1e3 << " mm";
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  EXPECT_TRUE(a.vertices.isApprox(b.vertices));
}

// Two planes of n x n points `gap` apart (5 mm grid), normals pointing away from each other;
// rows [0, n^2) are the +y side.
void two_sided_sheet(int n, float gap, MatX3f* p, MatX3f* q) {
  p->resize(2 * n * n, 3);
  q->resize(2 * n * n, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int s = 0; s < 2; ++s) {
        const int r = s * n * n + i * n + j;
        p->row(r) << 0.005f * i, (s ? -0.5f : 0.5f) * gap, 0.005f * j;
        q->row(r) << 0, s ? -1.f : 1.f, 0;
      }
}

TEST(ShellThickening, TwoSidesOfASheetMoveApartAndBack) {
  // Two planes of points 2 mm apart, normals pointing away from each other (a sheet).
  const int n = 40;
  MatX3f p, q;
  two_sided_sheet(n, 0.002f, &p, &q);
  ShellThickeningOptions o;
  o.target = 0.01;
  o.lateral = 0.006;
  const ShellThickening t = thicken_thin_shells(p, q, o);
  EXPECT_EQ(t.thin_points, 2 * n * n);
  EXPECT_NEAR(t.min_thickness, 0.002, 1e-6);
  EXPECT_NEAR(t.offset.maxCoeff(), 0.004, 1e-6);
  EXPECT_NEAR(t.points(0, 1) - t.points(n * n, 1), 0.01, 1e-6) << "the sheet is target thick";
  // A mesh on the displaced points comes back onto the original ones.
  Mesh m;
  m.vertices = t.points;
  m.normals = q;
  m.faces.resize(0, 3);
  EXPECT_EQ(undo_thickening(t, 0.005, &m), 2 * n * n);
  EXPECT_LT((m.vertices - p).cwiseAbs().maxCoeff(), 1e-5f);
  // Facing surfaces (a gap) are not a sheet.
  MatX3f gap_normals = -q;
  EXPECT_EQ(thicken_thin_shells(p, gap_normals, o).thin_points, 0);
  EXPECT_THROW(thicken_thin_shells(p, q, ShellThickeningOptions{}), Error);
}

TEST(ShellThickening, CrossedSidesAreUncrossedNotTakenForAGap) {
  // A 2 mm sheet where every 4th point of the +y side, in both directions, has dipped 3 mm, to
  // 1 mm *behind* the -y side (a posed skirt's two sides move independently and 7 % of its
  // points cross). Without `crossed`, each dipped point sees the -y side 1 mm in front, a gap,
  // and is capped at 40 % of it, as is the point below it: the sides stay crossed and cancel.
  // With it, the dipped point takes its side's averaged push and ends up in front again.
  const int n = 30;
  MatX3f p, q;
  two_sided_sheet(n, 0.002f, &p, &q);
  std::vector<int> patch;
  for (int i = 4; i < n - 4; i += 4)
    for (int j = 4; j < n - 4; j += 4) {
      patch.push_back(i * n + j);
      p(i * n + j, 1) = -0.002f;
    }
  ShellThickeningOptions o;
  o.target = 0.01;
  o.lateral = 0.006;
  o.smoothing = 0.01;
  const auto worst_crossing = [&](const ShellThickening& t) {
    // The least that a dipped point lies in front of the -y point below it (> 0: uncrossed).
    float worst = std::numeric_limits<float>::infinity();
    for (int r : patch) worst = std::min(worst, t.points(r, 1) - t.points(n * n + r, 1));
    return worst;
  };
  const ShellThickening gap = thicken_thin_shells(p, q, o);
  EXPECT_LT(worst_crossing(gap), 0.f) << "without `crossed` the dipped points stay behind the other side";
  o.crossed = 0.002;
  const ShellThickening t = thicken_thin_shells(p, q, o);
  EXPECT_GT(worst_crossing(t), 0.004f) << "the dipped points are back in front, most of the target apart";
  for (int r : patch) EXPECT_GT(t.offset[r], 0.003f) << r;
  // A real gap (two surfaces facing each other 2 mm apart, nearer than `crossed`) stays open.
  two_sided_sheet(n, 0.002f, &p, &q);
  MatX3f facing = -q;
  EXPECT_EQ(thicken_thin_shells(p, facing, o).thin_points, 0);
}

TEST(ShellThickening, DetectionDepthAndTargetAreApart) {
  // detect 5 mm, target 10 mm: a 2 mm sheet is pushed to 10 mm, a 7 mm slab (a finger) is left.
  MatX3f p, q;
  ShellThickeningOptions o;
  o.target = 0.01;
  o.detect = 0.005;
  o.lateral = 0.006;
  two_sided_sheet(20, 0.002f, &p, &q);
  const ShellThickening sheet = thicken_thin_shells(p, q, o);
  EXPECT_EQ(sheet.thin_points, 2 * 20 * 20);
  EXPECT_NEAR(sheet.points(0, 1) - sheet.points(400, 1), 0.01, 1e-6);
  two_sided_sheet(20, 0.007f, &p, &q);
  EXPECT_EQ(thicken_thin_shells(p, q, o).thin_points, 0);
  o.detect = 0.011;  // above the target
  EXPECT_THROW(thicken_thin_shells(p, q, o), Error);
}

}  // namespace
}  // namespace spa::mesh
