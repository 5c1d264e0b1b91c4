// Garment points (issue #21 section 2): the body's skinning weights diffuse outwards so a point
// between two limbs blends both; harmonic skinning carries the weights of a garment's anchors
// along it (linearly along a strip); only scan surface far from the body (and not debris) gets points,
// at the body's density; and a `tiny` run on a skirt subject keeps the posed skirt covered by
// avatar points where the body-only avatar leaves it bare.
#include <gtest/gtest.h>

#include "spa/avatar/pose_avatar.h"
#include "spa/core/mesh.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/xhumans.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/io/npz.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "spa/synth/thin_shells.h"
#include "spa/train/garment_prior.h"
#include "spa/train/trainer.h"
#include "test_util.h"
#include "tiny_world.h"

namespace spa::train {
namespace {

constexpr int kJ = 55;

// Two "legs" 20 cm apart: vertices at x = -0.1 skinned to joint 1, at x = +0.1 to joint 2.
TEST(GarmentPrior, DiffusedWeightsBlendTheLimbsAPointLiesBetween) {
  MatX3f legs(40, 3);
  MatXf w = MatXf::Zero(40, kJ);
  for (int i = 0; i < 40; ++i) {
    const bool left = i < 20;
    legs.row(i) << (left ? -0.1f : 0.1f), -0.02f * (i % 20), 0.0f;
    w(i, left ? 1 : 2) = 1;
  }
  MatX3f p(2, 3);
  p << 0.0f, -0.2f, 0.0f,   // midway, 10 cm from both
      -0.09f, -0.2f, 0.0f;  // 1 cm from the left leg
  VecXf d(2);
  d << 0.1f, 0.01f;
  const MatXf out = diffuse_skinning(p, d, legs, w, 0.06);
  EXPECT_NEAR(out.row(0).sum(), 1.0, 1e-5);
  EXPECT_NEAR(out(0, 1), 0.5, 0.02) << "a point between the legs follows both";
  EXPECT_NEAR(out(0, 2), 0.5, 0.02);
  EXPECT_GT(out(1, 1), 0.95) << "a point on the left leg follows it";
  EXPECT_THROW(diffuse_skinning(p, d, legs, w, 0.0), Error);
}

// A strip 1 m long sampled every 2 cm, anchored at its two ends (x = 0 on joint 1, x = 1 on
// joint 2): the harmonic interpolation along it is linear in x (the 1-D Laplace equation), whatever
// the input rows of its inner points; a separate piece with no anchor keeps its own rows.
TEST(GarmentPrior, HarmonicWeightsInterpolateAlongTheGarmentFromItsAnchors) {
  const int nx = 51, ny = 4;
  MatX3f p(nx * ny + 3, 3);
  MatXf w = MatXf::Zero(p.rows(), kJ);
  std::vector<uint8_t> anchor(static_cast<size_t>(p.rows()), 0);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const int r = i * ny + j;
      p.row(r) << 0.02f * i, 0.02f * j, 0.0f;
      anchor[r] = i == 0 || i == nx - 1;
      w(r, i == nx - 1 ? 2 : (i == 0 ? 1 : 9)) = 1;  // inner rows on joint 9: to be replaced
    }
  for (int q = 0; q < 3; ++q) {  // the loose piece, 1 m away
    p.row(nx * ny + q) << 0.02f * q, 1.0f, 0.0f;
    w(nx * ny + q, 5) = 1;
  }
  int64_t interpolated = 0;
  const MatXf out = harmonic_skinning(p, w, anchor, 8, &interpolated);
  EXPECT_EQ(interpolated, (nx - 2) * ny);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const int r = i * ny + j;
      ASSERT_NEAR(out.row(r).sum(), 1.0, 1e-5) << r;
      ASSERT_NEAR(out(r, 2), i / (nx - 1.0), 0.03) << "x = " << 0.02 * i;
      ASSERT_NEAR(out(r, 1), 1 - i / (nx - 1.0), 0.03) << "x = " << 0.02 * i;
      ASSERT_NEAR(out(r, 9), 0.0, 1e-6);
    }
  for (int q = 0; q < 3; ++q) EXPECT_EQ(out(nx * ny + q, 5), 1.0f) << "no anchor: the input row stays";
  EXPECT_THROW(harmonic_skinning(p, w, std::vector<uint8_t>(3, 0), 8), Error);
  EXPECT_THROW(harmonic_skinning(p, w, anchor, 0), Error);
}

Mesh concat(const std::vector<Mesh>& parts) {
  Mesh m;
  int64_t nv = 0, nf = 0;
  for (const auto& p : parts) nv += p.num_vertices(), nf += p.num_faces();
  m.vertices.resize(nv, 3);
  m.faces.resize(nf, 3);
  int64_t v = 0, f = 0;
  for (const auto& p : parts) {
    m.vertices.middleRows(v, p.num_vertices()) = p.vertices;
    m.faces.middleRows(f, p.num_faces()) = p.faces.array() + static_cast<int>(v);
    v += p.num_vertices(), f += p.num_faces();
  }
  return m;
}

// A slab "body", a sheet 5 cm in front of it and a debris triangle: only the sheet is garment.
TEST(GarmentPrior, OnlyFarSurfaceGetsPointsAtTheBodysDensity) {
  Mesh body = synth::make_thin_sheet(0.3, 0.3, 0.1, 0.02);
  Mesh sheet = synth::make_thin_sheet(0.2, 0.2, 0.004, 0.02);
  sheet.vertices.col(1).array() += 0.1f;  // about 5 cm above the slab's top (y = 0.05)
  Mesh debris;
  debris.vertices.resize(3, 3);
  debris.vertices << 0.5f, 0.0f, 0.0f, 0.51f, 0.0f, 0.0f, 0.5f, 0.01f, 0.0f;
  debris.faces.resize(1, 3);
  debris.faces << 0, 1, 2;
  const Mesh scan = concat({body, sheet, debris});
  MatXf w = MatXf::Zero(body.num_vertices(), kJ);
  for (int64_t v = 0; v < body.num_vertices(); ++v) w(v, body.vertices(v, 0) < 0 ? 1 : 2) = 1;
  GarmentOptions o;
  const int64_t body_points = 4000;
  const GarmentPrior g = garment_prior(scan, body.vertices, body.faces, w, body_points, o, 7);
  ASSERT_EQ(static_cast<int64_t>(g.far_face.size()), scan.num_faces());
  for (int64_t f = 0; f < scan.num_faces(); ++f)
    ASSERT_EQ(g.far_face[f], f >= body.num_faces() && f < body.num_faces() + sheet.num_faces()) << "face " << f;
  const double sheet_area = face_areas(sheet.vertices, sheet.faces).cast<double>().sum();
  EXPECT_NEAR(g.far_area, sheet_area, 1e-6);
  EXPECT_NEAR(g.body_area, face_areas(body.vertices, body.faces).cast<double>().sum(), 1e-6);
  EXPECT_EQ(g.size(), std::llround(body_points * sheet_area / g.body_area));
  const MatX3f pts = to_matx3f(g.positions);
  const geometry::ClosestPointQuery on_sheet(sheet.vertices, sheet.faces);
  for (int64_t i = 0; i < pts.rows(); ++i) ASSERT_LT(on_sheet.query(pts.row(i).transpose()).distance, 1e-5);
  EXPECT_EQ(g.weights.size(0), g.size());
  EXPECT_TRUE(torch::allclose(g.weights.sum(1), torch::ones({g.size()}), 1e-5, 1e-5));
  EXPECT_EQ(g.labels.size(0), g.size());
  o.density = 0;
  EXPECT_EQ(garment_prior(scan, body.vertices, body.faces, w, body_points, o, 7).size(), 0);
  o.skinning = "geodesic";
  EXPECT_THROW(garment_prior(scan, body.vertices, body.faces, w, body_points, o, 7), Error);
}

// A slab "body" whose left half (x < 0) the scan shows, with a sheet 5 cm above the right half:
// the right half's faces are hidden under the sheet, the left half's lie on the scan.
// A 30 cm slab in 2 cm cells stands for the body. The scan is the slab's left half (x < 0) and a
// 4 mm sheet over the right half, its underside 4.8 cm above the slab's top (y = 0.05): a skirt.
struct HalfCoveredSlab {
  Mesh body, left, sheet;
  HalfCoveredSlab() : body(synth::make_thin_sheet(0.3, 0.3, 0.1, 0.02)), left(body) {
    std::vector<Eigen::RowVector3i> kept;
    for (int64_t f = 0; f < body.num_faces(); ++f)
      if (centroid_x(f) < 0) kept.push_back(body.faces.row(f));
    left.faces.resize(static_cast<int64_t>(kept.size()), 3);
    for (size_t f = 0; f < kept.size(); ++f) left.faces.row(static_cast<int64_t>(f)) = kept[f];
    sheet = synth::make_thin_sheet(0.15, 0.3, 0.004, 0.02);
    sheet.vertices.col(0).array() += 0.075f;  // over x in [0, 0.15]
    sheet.vertices.col(1).array() += 0.1f;
  }
  float centroid_x(int64_t f) const {
    float cx = 0;
    for (int k = 0; k < 3; ++k) cx += body.vertices(body.faces(f, k), 0) / 3;
    return cx;
  }
  // Visible faces under the sheet, past x = 6 cm.
  int64_t visible_under_sheet(const std::vector<uint8_t>& hidden) const {
    int64_t n = 0;
    for (int64_t f = 0; f < body.num_faces(); ++f) n += centroid_x(f) > 0.06f && !hidden[f];
    return n;
  }
};

TEST(GarmentPrior, BodyFacesFarFromTheScanAreHidden) {
  const HalfCoveredSlab slab;
  const Mesh& body = slab.body;
  const Mesh scan = concat({slab.left, slab.sheet});
  const std::vector<uint8_t> hidden = hidden_body_faces(scan, body.vertices, body.faces, 0.03);
  ASSERT_EQ(static_cast<int64_t>(hidden.size()), body.num_faces());
  int64_t right = 0;
  for (int64_t f = 0; f < body.num_faces(); ++f) {
    const float cx = slab.centroid_x(f);
    // On the scan: distance 0. Past x = 6 cm the nearest scan surface is the sheet (>= 4.8 cm) or
    // the left half (>= 4 cm away, its faces reach at most one 2 cm cell past x = 0).
    if (cx < 0) EXPECT_EQ(hidden[f], 0) << "face " << f << " lies on the scan";
    if (cx > 0.06f) {
      EXPECT_EQ(hidden[f], 1) << "face " << f << " at x = " << cx << " is under the sheet";
      ++right;
    }
  }
  EXPECT_GT(right, 100);
  // A scrap of scan touching the hidden half's top (a thigh that grazes the skirt) makes an
  // island of visible faces there; min_visible_area hides it again, not the big left half.
  Mesh scrap = synth::make_thin_sheet(0.02, 0.02, 0.004, 0.01);
  scrap.vertices.col(0).array() += 0.12f;
  scrap.vertices.col(1).array() += 0.052f;
  const Mesh grazed = concat({slab.left, slab.sheet, scrap});
  EXPECT_GT(slab.visible_under_sheet(hidden_body_faces(grazed, body.vertices, body.faces, 0.03)), 0)
      << "no island to hide";
  const std::vector<uint8_t> no_islands = hidden_body_faces(grazed, body.vertices, body.faces, 0.03, 0.01);
  EXPECT_EQ(slab.visible_under_sheet(no_islands), 0);
  for (int64_t f = 0; f < body.num_faces(); ++f)
    if (slab.centroid_x(f) < 0) ASSERT_EQ(no_islands[f], 0) << "face " << f << " of the big visible half was hidden";
  for (uint8_t h : hidden_body_faces(scan, body.vertices, body.faces, 0.2)) ASSERT_EQ(h, 0) << "nothing is 20 cm away";
  EXPECT_THROW(hidden_body_faces(scan, body.vertices, body.faces, 0.0), Error);
}

// A narrow strip of scan along the hidden half's top, joined to the visible half (a thigh that
// grazes the skirt along a line): its visible faces are no island, so only the opening hides them.
TEST(GarmentPrior, NarrowVisibleNecksInsideTheHiddenPartAreHidden) {
  const HalfCoveredSlab slab;
  const Mesh& body = slab.body;
  Mesh strip = synth::make_thin_sheet(0.14, 0.004, 0.004, 0.01);  // x in [-0.01, 0.13], 4 mm wide
  strip.vertices.col(0).array() += 0.06f;
  strip.vertices.col(1).array() += 0.052f;  // on the slab's top
  const Mesh scan = concat({slab.left, slab.sheet, strip});
  const std::vector<uint8_t> distance_only = hidden_body_faces(scan, body.vertices, body.faces, 0.015);
  ASSERT_GT(slab.visible_under_sheet(distance_only), 0) << "the strip leaves no visible faces to hide";
  const std::vector<uint8_t> cleaned = hidden_body_faces(scan, body.vertices, body.faces, 0.015, 1e-6);
  EXPECT_EQ(slab.visible_under_sheet(cleaned), 0) << "the neck along the strip stays visible";
  for (int64_t f = 0; f < body.num_faces(); ++f)
    if (slab.centroid_x(f) < -0.02f)
      ASSERT_EQ(cleaned[f], 0) << "face " << f << " of the wide visible half was hidden";
}

// Garment coverage: mean distance from the posed test scans' far-from-body samples to the
// nearest posed avatar point.
double garment_coverage_mm(const TinyWorld& w, const avatar::Avatar& a) {
  const auto sub = data::open_xhumans(w.subject);
  double sum = 0;
  int64_t n = 0;
  for (const auto& ref : sub.test) {
    const auto f = data::load_frame(ref, w.model);
    avatar::PoseOptions po;
    po.decode_colors = false;
    const MatX3f posed = to_matx3f(avatar::pose_avatar(a, w.model, f.params, po).points[0]);
    const MatX3f body_v = to_matx3f(w.model.forward(f.params).vertices[0]);
    const geometry::ClosestPointQuery body(body_v, to_matx3i(w.model.faces()));
    const geometry::KdTree tree(posed);
    const auto s = geometry::sample_surface(f.scan, 20000, 3);
    for (int64_t i = 0; i < s.size(); ++i) {
      if (body.query(s.points.row(i).transpose()).distance < 0.02f) continue;
      float d2 = 0;
      tree.nearest(s.points.row(i).data(), &d2);
      sum += std::sqrt(d2), ++n;
    }
  }
  EXPECT_GT(n, 1000) << "the skirt subject's scans should have plenty of surface far from the body";
  return 1000 * sum / std::max<int64_t>(n, 1);
}

// Trains w's subject with o into w.dir / name.
TrainResult train_in(const TinyWorld& w, const char* name, const TrainOptions& o) {
  TrainRequest r;
  r.subject = w.subject;
  r.out = w.dir / name;
  r.model_path = w.model_path;
  return train_avatar(w.model, r, o);
}

TEST(GarmentPoints, TinyRunOnASkirtKeepsTheSkirtCovered) {
  static TinyWorld w("garment_world", "clothed-loose");
  auto run = [&](double density, const char* name) {
    TrainOptions o = TrainOptions::preset_options("tiny");
    o.garment_density = density;
    o.garment_coupling = -1;  // fitted to the scans
    return train_in(w, name, o);
  };
  const TrainResult with = run(1.0, "with"), without = run(0.0, "without");
  ASSERT_TRUE(with.completed && without.completed);
  const int64_t garment = (with.avatar.face_ids < 0).sum().item<int64_t>();
  EXPECT_GT(garment, 100) << "the skirt should get points of its own";
  EXPECT_EQ(with.avatar.num_points(), TrainOptions::preset_options("tiny").semantic_points + garment);
  EXPECT_EQ((without.avatar.face_ids < 0).sum().item<int64_t>(), 0);
  // The reloaded avatar keeps them.
  EXPECT_EQ(avatar::Avatar::load(w.dir / "with").num_points(), with.avatar.num_points());
  // The coupling was fitted to the scans and the config records the value used.
  const double coupling = with.avatar.config.value("garment_coupling", -2.0);
  EXPECT_GE(coupling, 0.0);
  EXPECT_LE(coupling, 1.0);
  EXPECT_EQ(with.avatar.config.value("garment_skinning", std::string()), "fitted");  // the default, then fitted
  // Garment points stay on their seeds, on the template scan (the first training frame, translation
  // removed), with the normal of the face they lie on: fitted like the body's they settled midway
  // between a thin garment's two walls, and the mesher cancelled the walls there.
  {
    const auto sub = data::open_xhumans(w.subject);
    auto tf = data::load_frame(sub.train.at(0), w.model);
    const Eigen::RowVector3f t(tf.params.transl[0][0].item<float>(), tf.params.transl[0][1].item<float>(),
                               tf.params.transl[0][2].item<float>());
    tf.scan.vertices.rowwise() -= t;
    const geometry::ClosestPointQuery scan(tf.scan.vertices, tf.scan.faces);
    const MatX3f face_normals = per_face_normals(tf.scan.vertices, tf.scan.faces);
    const MatX3f P = to_matx3f(with.avatar.points), Nrm = to_matx3f(with.avatar.normals);
    const auto fid = with.avatar.face_ids.accessor<int64_t, 1>();
    int64_t checked = 0, off = 0, flipped = 0;
    for (int64_t i = 0; i < P.rows(); ++i) {
      if (fid[i] >= 0) continue;
      const auto hit = scan.query(P.row(i).transpose());
      off += hit.distance > 1e-4f;
      flipped += face_normals.row(hit.face).dot(Nrm.row(i)) < 0;  // the other wall's normal
      ++checked;
    }
    EXPECT_EQ(checked, garment);
    EXPECT_EQ(off, 0) << "garment points moved off the template scan";
    EXPECT_EQ(flipped, 0) << "garment points whose normal is not their face's";
  }
  const double cov_with = garment_coverage_mm(w, with.avatar), cov_without = garment_coverage_mm(w, without.avatar);
  std::cout << "skirt coverage on test poses: " << cov_with << " mm with garment points, " << cov_without
            << " mm without\n";
  EXPECT_LT(cov_with, 0.5 * cov_without);  // measured 11.0 vs 67.6 mm (fitted; 10.8 with the coupled harmonic weights)
  EXPECT_LT(cov_with, 20.0);
}

// The cpu and demo presets have garment points on: a tight subject (no scan surface beyond
// garment_distance) must get none and train exactly as without them.
TEST(GarmentPoints, ATightSubjectGetsNoneAndTrainsAsWithout) {
  static TinyWorld w("tight_world", "clothed");
  auto run = [&](double density, const char* name) {
    TrainOptions o = TrainOptions::preset_options("tiny");
    o.stage0_steps = 20;
    o.geometry_steps = 10;
    o.semantic_steps = 5;
    o.ae_steps = 5;
    o.appearance_steps = 5;
    o.garment_density = density;
    return train_in(w, name, o);
  };
  const TrainResult with = run(1.0, "with"), without = run(0.0, "without");
  ASSERT_TRUE(with.completed && without.completed);
  EXPECT_EQ((with.avatar.face_ids < 0).sum().item<int64_t>(), 0);
  ASSERT_EQ(with.avatar.num_points(), without.avatar.num_points());
  EXPECT_TRUE(torch::equal(with.avatar.points, without.avatar.points));
  EXPECT_TRUE(torch::equal(with.avatar.features, without.avatar.features));
}

}  // namespace
}  // namespace spa::train
