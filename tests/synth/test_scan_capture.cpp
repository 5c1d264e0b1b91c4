// make-subject's capture scans (issue #16 section 3): holes where no camera looks, debris and
// non-manifold fins, seams with duplicated vertices, an order unrelated to the body, and the
// loaders and samplers unaffected by any of it.
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "data/data_fixtures.h"
#include "spa/data/xhumans.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/io/ply.h"
#include "spa/mesh/mesh_checks.h"

namespace spa::data {
namespace {

using test::tiny_model;
using test::tiny_subject;
using geometry::sample_surface;
using geometry::SurfaceSamples;
using namespace spa::synth;  // the generator under test

// The same subject as tiny_subject("clothed-loose"), with capture artefacts.
const fs::path& capture_subject() {
  static spa::test::TempDir dir("spa_subject_capture");
  static const fs::path root = [] {
    SubjectOptions o = test::tiny_subject_options("clothed-loose");
    o.formats = "pkl,ply";
    o.capture = true;
    o.debris = 10;
    make_subject(tiny_model(), "synthetic(3000)", dir.path() / "subject", o);
    return dir.path() / "subject";
  }();
  return root;
}

const char* kFrame = "train/Take1/meshes_ply/mesh-f00001.ply";

TEST(CaptureScans, HaveHolesFinsAndSeams) {
  const Mesh clean = io::read_ply(tiny_subject("clothed-loose") / kFrame);
  const Mesh scan = io::read_ply(capture_subject() / kFrame);
  const mesh::TopologyReport c = mesh::check_topology(clean), s = mesh::check_topology(scan);
  EXPECT_GT(s.boundary_edges, c.boundary_edges + 50) << "occlusion holes: " << s.summary();
  // 10 fins: each one on an interior edge makes it non-manifold (one may land on a hole's rim).
  EXPECT_GE(s.nonmanifold_edges, 7) << "fins: " << s.summary();
  EXPECT_EQ(c.nonmanifold_edges, 0) << c.summary();
  EXPECT_GT(s.components, 10) << "floating debris: " << s.summary();
  // Seams: vertices at exactly the position of another one.
  const geometry::KdTree tree(scan.vertices);
  int64_t duplicated = 0;
  for (int64_t v = 0; v < scan.num_vertices(); ++v) {
    int64_t idx[2];
    float d2[2];
    tree.knn(scan.vertices.row(v).data(), 2, idx, d2);
    duplicated += d2[1] == 0.0f;
  }
  EXPECT_GT(duplicated, 100);
}

TEST(CaptureScans, SolesAreCutAndMostOfTheSurfaceStays) {
  const Mesh clean = io::read_ply(tiny_subject("clothed-loose") / kFrame);
  const Mesh scan = io::read_ply(capture_subject() / kFrame);
  // Soles: area of the faces within 2 cm of the floor that face down; no camera of the rig looks
  // at them from below (only their tilted rims are seen from the lowest cameras).
  auto sole_area = [](const Mesh& m) {
    const MatX3f fn = per_face_normals(m.vertices, m.faces);
    const float floor = m.vertices.col(1).minCoeff();
    double area = 0;
    for (int64_t f = 0; f < m.num_faces(); ++f) {
      const Eigen::Vector3f a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                            c = m.vertices.row(m.faces(f, 2));
      if (fn(f, 1) < -0.7f && std::max({a.y(), b.y(), c.y()}) < floor + 0.02f) area += 0.5 * (b - a).cross(c - a).norm();
    }
    return area;
  };
  const double before = sole_area(clean), after = sole_area(scan);
  EXPECT_GT(before, 1e-3) << "the clean scan has soles (m^2)";
  EXPECT_LT(after, 0.3 * before) << "sole area " << before << " -> " << after << " m^2";
  // Every clean face is either kept or was cut; the kept surface stays most of the scan.
  EXPECT_GT(scan.num_faces(), clean.num_faces() * 7 / 10);
  EXPECT_LT(scan.num_faces(), clean.num_faces());
}

TEST(CaptureScans, VertexOrderIsUnrelatedToTheBody) {
  const Mesh clean = io::read_ply(tiny_subject("clothed-loose") / kFrame);
  const Mesh scan = io::read_ply(capture_subject() / kFrame);
  const geometry::KdTree tree(clean.vertices);
  int64_t increasing = 0, pairs = 0, prev = -1;
  for (int64_t v = 0; v < scan.num_vertices(); ++v) {
    float d2 = 0;
    const int64_t j = tree.nearest(scan.vertices.row(v).data(), &d2);
    if (d2 > 0) continue;  // debris
    if (prev >= 0) {
      increasing += j > prev;
      ++pairs;
    }
    prev = j;
  }
  ASSERT_GT(pairs, 1000);
  // The clean scan keeps the canonical order (nearly all pairs increase); a shuffled one about half.
  EXPECT_NEAR(double(increasing) / pairs, 0.5, 0.05);
}

TEST(CaptureScans, LoadAndSampleLikeCleanOnes) {
  const XHumansSubject s = open_xhumans(capture_subject());
  const std::optional<AtlasConventionReport> atlas = check_atlas_convention(s);
  ASSERT_TRUE(atlas.has_value());
  EXPECT_FALSE(atlas->disagrees()) << "pkl atlas and ply colours still agree after seams and shuffling";
  EXPECT_LT(atlas->as_read().mean_error, 0.05);
  ASSERT_FALSE(s.train.empty());
  const ScanFrame f = load_frame(s.train.front(), tiny_model());
  const ScanFrame g = load_frame(open_xhumans(tiny_subject("clothed-loose")).train.front(), tiny_model());
  // Samples of the shuffled, seamed, holed scan lie on the clean scan's surface: their distances to
  // dense clean samples are those of other clean samples (the sampling floor), debris aside.
  const SurfaceSamples b = sample_surface(g.scan, 200000, 1);
  const geometry::KdTree tree(b.points);
  auto p98 = [&](const MatX3f& points) {
    std::vector<float> d(static_cast<size_t>(points.rows()));
    for (int64_t i = 0; i < points.rows(); ++i) {
      float d2 = 0;
      tree.nearest(points.row(i).data(), &d2);
      d[static_cast<size_t>(i)] = std::sqrt(d2);
    }
    std::nth_element(d.begin(), d.begin() + d.size() * 98 / 100, d.end());
    return d[d.size() * 98 / 100];
  };
  const float floor = p98(sample_surface(g.scan, 20000, 2).points), capture = p98(sample_surface(f.scan, 20000, 2).points);
  EXPECT_LT(capture, 1.1f * floor + 0.0005f) << "98th percentile distance " << capture << " m, clean samples " << floor;
}

}  // namespace
}  // namespace spa::data
