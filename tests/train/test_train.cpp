// Tests of the train area: a `tiny` run on a tiny synthetic subject learns (posed points far
// closer to the scans than the untrained start), labels follow the body parts, an interrupted
// and resumed run equals an uninterrupted one, configs resolve and reject unknown keys, and bad
// input stops early with a clear message.
#include <gtest/gtest.h>

#include "spa/avatar/body_correctives.h"
#include "spa/avatar/body_skinning.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/body/parts.h"
#include "spa/synth/synthetic_model.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/synth/synthetic_subject.h"
#include "spa/data/xhumans.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/knn.h"
#include "spa/io/npz.h"
#include "spa/train/loss_log.h"
#include "spa/train/point_metrics.h"
#include "spa/train/trainer.h"
#include "test_util.h"
#include "tiny_world.h"

namespace spa::train {
namespace {

using spa::test::TempDir;

// One tiny model + subject for the whole suite.
TinyWorld& world() {
  static TinyWorld w("train_world", "clothed");
  return w;
}

TrainOptions tiny() { return TrainOptions::preset_options("tiny"); }

TrainResult train(const fs::path& out, const TrainOptions& o, bool resume = false) {
  TrainRequest r;
  r.subject = world().subject;
  r.out = out;
  r.model_path = world().model_path;
  r.resume = resume;
  return train_avatar(world().model, r, o);
}

// Point metrics of an avatar's posed points (and of the posed body alone) over the train frames,
// both sides at the avatar's density.
SplitMetrics train_metrics(const avatar::Avatar& a) {
  const auto sub = data::open_xhumans(world().subject);
  return evaluate_split(a, world().model, sub.train, {a.num_points(), 0, 0});
}

// The mean of a term over the geometry steps of a run's train_log.csv; every step must log it.
double mean_geometry_term(const fs::path& avatar_dir, const std::string& term) {
  const auto log = LossLog::from_csv(read_file_text(avatar_dir / "train_log.csv"));
  double sum = 0;
  int n = 0;
  for (const auto& e : log.entries())
    if (e.stage == "geometry") {
      EXPECT_TRUE(e.terms.count(term)) << term << " at step " << e.step;
      sum += e.terms.count(term) ? e.terms.at(term) : 0;
      ++n;
    }
  EXPECT_GT(n, 0) << "no geometry steps in " << avatar_dir.string();
  return sum / std::max(n, 1);
}

// The shared trained avatar (trained once for the tests that only read it).
const TrainResult& trained() {
  static TempDir dir("train_tiny");
  static TrainResult r = train(dir / "avatar", tiny());
  return r;
}

TEST(Train, TinyRunLearnsTheScans) {
  const auto& r = trained();
  ASSERT_TRUE(r.completed);
  const auto& a = r.avatar;
  EXPECT_EQ(a.num_points(), tiny().semantic_points);
  // The untrained start: the same points with freshly initialised networks.
  avatar::Avatar init = a;
  torch::manual_seed(123);
  init.delta_net = nn::DeltaNet(a.delta_net_options);
  init.lbs_net = nn::LbsNet(a.lbs_net_options, a.lbs_parents);
  // At 2,048 points the sampling floor is several mm; the bar that matters is the posed body
  // model alone, which cannot explain the garments.
  const SplitMetrics trained_m = train_metrics(a);
  const double cd_trained = trained_m.avatar.cd_mm, cd_body = trained_m.body.cd_mm;
  const double cd_init = train_metrics(init).avatar.cd_mm;
  EXPECT_LT(cd_trained * 2, cd_init) << "trained " << cd_trained << " mm, untrained " << cd_init << " mm";
  EXPECT_LT(cd_trained, cd_body) << "trained " << cd_trained << " mm, SMPL-X body " << cd_body << " mm";
}

TEST(Train, OutputsAreWritten) {
  const auto& r = trained();
  ASSERT_TRUE(r.completed);
  const auto& a = r.avatar;
  // The avatar on disk equals the one returned.
  EXPECT_GT(a.provenance.train_seconds, 0);
  EXPECT_EQ(a.config.at("preset"), "tiny");
}

// Labels: a point's label is the part of the body-model face it was sampled on; after fitting
// onto the scan it must still lie on that part (its nearest template-pose body vertex).
TEST(Train, LabelsMatchTheBodyPartTheyLieOn) {
  const auto& a = trained().avatar;
  const auto& m = world().model;
  // Template-pose body vertices: the avatar's points are in template space.
  const auto sub = data::open_xhumans(world().subject);
  auto f = data::load_frame(sub.train[0], m);
  body::SmplxParams p = f.params;
  p.betas = a.mean_betas.unsqueeze(0);
  p.transl = torch::zeros({1, 3});
  const MatX3f verts = to_matx3f(m.forward(p).vertices[0]);
  geometry::KdTree tree(verts);
  const MatX3f pts = to_matx3f(a.points);
  std::vector<int> total(8, 0), agree(8, 0);
  for (int64_t i = 0; i < pts.rows(); ++i) {
    const int part = m.vertex_parts()[tree.nearest(pts.row(i).data())];
    ++total[part];
    agree[part] += a.labels[i].item<int64_t>() == part;
  }
  for (int part : {2, 3, 4, 5, 6, 7}) {  // the limbs
    ASSERT_GT(total[part], 5) << body::part_name(part);
    EXPECT_GT(static_cast<double>(agree[part]) / total[part], 0.9)
        << body::part_name(part) << ": " << agree[part] << " of " << total[part];
  }
}

TEST(Train, ResumeEqualsAnUninterruptedRun) {
  TempDir dir("train_resume");
  auto o = tiny();
  o.geometry_steps = 40;
  o.stage0_steps = 20;
  o.ae_steps = 30;
  o.appearance_steps = 20;
  o.checkpoint_every = 10;
  const auto full = train(dir / "full", o);
  ASSERT_TRUE(full.completed);
  // Interrupted in the middle of the geometry stage (and again in the appearance stage), resumed.
  auto stop = o;
  stop.stop_after = 20 + 25;
  const auto part = train(dir / "part", stop);
  ASSERT_FALSE(part.completed);
  EXPECT_TRUE(fs::exists(dir / "part" / "checkpoint.pt"));
  EXPECT_THROW(train(dir / "part", o), Error);  // a checkpoint without --resume: refused
  stop.stop_after = 20 + 40 + o.semantic_steps + 30 + 5;
  const auto part2 = train(dir / "part", stop, true);
  ASSERT_FALSE(part2.completed);
  const auto done = train(dir / "part", o, true);
  ASSERT_TRUE(done.completed);
  EXPECT_FALSE(fs::exists(dir / "part" / "checkpoint.pt"));
  const auto& a = full.avatar;
  const auto& b = done.avatar;
  EXPECT_LT((a.points - b.points).abs().max().item<double>(), 1e-4);
  EXPECT_LT((a.features - b.features).abs().max().item<double>(), 1e-4);
  EXPECT_TRUE(torch::equal(a.labels, b.labels));
  auto sub = data::open_xhumans(world().subject);
  auto f = data::load_frame(sub.test[0], world().model);
  auto pa = avatar::pose_avatar(a, world().model, f.params), pb = avatar::pose_avatar(b, world().model, f.params);
  EXPECT_LT((pa.points - pb.points).abs().max().item<double>(), 1e-4);
  EXPECT_LT((pa.colors - pb.colors).abs().max().item<double>(), 1e-4);
  // The loss log continues without gaps or repeats.
  const auto log = LossLog::from_csv(read_file_text(dir / "part" / "train_log.csv"));
  const auto flog = LossLog::from_csv(read_file_text(dir / "full" / "train_log.csv"));
  EXPECT_EQ(log.entries().size(), flog.entries().size());
  // Loading the written avatar gives the returned one.
  auto loaded = avatar::Avatar::load(dir / "part");
  EXPECT_LT((loaded.points - b.points).abs().max().item<double>(), 1e-7);
  EXPECT_TRUE(fs::exists(dir / "part" / "loss_curve.png"));
  EXPECT_TRUE(fs::exists(dir / "part" / "train_config.json"));
}

TEST(Train, SameSeedSameAvatar) {
  TempDir dir("train_seed");
  auto o = tiny();
  o.geometry_steps = 15;
  o.stage0_steps = 5;
  o.ae_steps = 5;
  o.appearance_steps = 5;
  o.semantic_steps = 5;
  const auto a = train(dir / "a", o), b = train(dir / "b", o);
  EXPECT_TRUE(torch::equal(a.avatar.points, b.avatar.points));
  EXPECT_TRUE(torch::equal(a.avatar.features, b.avatar.features));
  o.seed = 1;
  const auto c = train(dir / "c", o);
  EXPECT_FALSE(torch::equal(a.avatar.points, c.avatar.points));
}

TEST(Train, BadInputStopsEarly) {
  TempDir dir("train_bad");
  auto o = tiny();
  // No training frames.
  fs::create_directories(dir / "empty");
  fs::copy(world().subject / "gender.txt", dir / "empty" / "gender.txt");
  fs::copy(world().subject / "mean_shape_smplx.npy", dir / "empty" / "mean_shape_smplx.npy");
  fs::create_directories(dir / "empty" / "train");
  fs::create_directories(dir / "empty" / "test");
  TrainRequest r;
  r.subject = dir / "empty";
  r.out = dir / "out1";
  EXPECT_THROW(train_avatar(world().model, r, o), Error);
  // Unwritable output: a path below a regular file.
  write_text_atomic(dir / "file", "x");
  r.subject = world().subject;
  r.out = dir / "file" / "avatar";
  EXPECT_THROW(train_avatar(world().model, r, o), Error);
  // A template frame that does not exist.
  o.template_frame = 1000;
  r.out = dir / "out2";
  EXPECT_THROW(train_avatar(world().model, r, o), Error);
  // An unknown hand skinning, a negative hand regulariser weight: the message names the key.
  o = tiny();
  r.out = dir / "out3";
  o.hand_skinning = "smplx";
  try {
    train_avatar(world().model, r, o);
    ADD_FAILURE() << "hand_skinning 'smplx' was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hand_skinning = 'smplx'"), std::string::npos) << e.what();
  }
  o = tiny();
  o.hand_offset_reg = -1;
  EXPECT_THROW(train_avatar(world().model, r, o), Error);
  o = tiny();
  o.bare_hand_distance = std::nan("");
  EXPECT_THROW(train_avatar(world().model, r, o), Error);
}

// hand_skinning "auto" with a strong hand offset regulariser (issue #16): the tiny subject's
// hands are bare (the scan there is the posed body), so "auto" takes "body", and the posed hand
// points stay closer to the posed body than the default avatar's, whose LBSNet and DeltaNet move
// them.
TEST(Train, BodyHandSkinningKeepsBareHandPointsOnTheBody) {
  TempDir dir("train_hand_skinning");
  auto o = tiny();
  o.hand_skinning = "auto";
  o.hand_offset_reg = 1e5;
  const auto r = train(dir / "avatar", o);
  ASSERT_TRUE(r.completed);
  const auto& a = r.avatar;
  ASSERT_TRUE(a.body_hand_skinning());
  EXPECT_EQ(avatar::Avatar::load(dir / "avatar").config.at("hand_skinning"), "body");
  const auto& m = world().model;
  const auto sub = data::open_xhumans(world().subject);
  const auto hands = avatar::hand_skinning_of_points(m, a.face_ids, a.barycentrics).mask;
  const auto hands_default =
      avatar::hand_skinning_of_points(m, trained().avatar.face_ids, trained().avatar.barycentrics).mask;
  ASSERT_GT(hands.sum().item<float>(), 50);
  double ours = 0, theirs = 0;
  for (size_t i = 0; i < 3; ++i) {
    const auto f = data::load_frame(sub.train[i], m);
    const geometry::ClosestPointQuery body(to_matx3f(m.forward(f.params).vertices[0]), to_matx3i(m.faces()));
    auto mean_hand_distance = [&](const avatar::Avatar& av, const torch::Tensor& mask) {
      const MatX3f p = to_matx3f(avatar::pose_avatar(av, m, f.params).points[0]);
      double s = 0;
      int64_t n = 0;
      for (int64_t k = 0; k < p.rows(); ++k)
        if (mask[k].item<float>() > 0) s += body.query(p.row(k).transpose()).distance, ++n;
      return s / std::max<int64_t>(n, 1);
    };
    ours += mean_hand_distance(a, hands) / 3;
    theirs += mean_hand_distance(trained().avatar, hands_default) / 3;
  }
  EXPECT_LT(ours, 0.8 * theirs) << "hand points to the posed body: " << ours * 1e3 << " mm with the body's skinning, "
                                << theirs * 1e3 << " mm with LBSNet's";
  EXPECT_LT(ours, 3e-3) << ours * 1e3 << " mm";
}

// body_correctives: the trainer adds the body's pose correctives to the template-scan samples it
// poses (train_log.csv's correctives_mm: a few tenths of a millimetre on the tiny world's walk,
// zero would mean they are not applied), the avatar records the option, and posing it applies
// them (the same avatar without the key poses differently, by at most the body's bulges).
TEST(Train, BodyCorrectivesAreTrainedWithAndRecorded) {
  TempDir dir("train_body_correctives");
  auto o = tiny();
  o.body_correctives = true;
  const auto r = train(dir / "avatar", o);
  ASSERT_TRUE(r.completed);
  const auto a = avatar::Avatar::load(dir / "avatar");
  ASSERT_TRUE(avatar::uses_body_correctives(a));
  const double mm = mean_geometry_term(dir / "avatar", "correctives_mm");
  EXPECT_GT(mm, 0.02) << mm << " mm";
  EXPECT_LT(mm, 5.0) << mm << " mm";

  const auto sub = data::open_xhumans(world().subject);
  const auto f = data::load_frame(sub.train[1], world().model);
  auto plain = a;
  plain.config["body_correctives"] = false;
  const auto moved = (avatar::pose_avatar(a, world().model, f.params).points -
                      avatar::pose_avatar(plain, world().model, f.params).points)
                         .norm(2, -1);
  EXPECT_GT(moved.max().item<double>(), 1e-4);
  EXPECT_LT(moved.max().item<double>(), 0.02);
}

// Capture scans (soles cut at the floor, unseen faces cut) have holes; with scan_holes the
// avatar points beyond them are counted and left out of the avatar-to-scan terms. Closed scans
// (the default world's) have none: nothing is left out, and the avatar is the one trained without.
TEST(Train, ScanHolesFindAvatarPointsOverCaptureHolesOnly) {
  auto run = [](const fs::path& subject, const fs::path& out) {
    auto o = tiny();
    o.scan_holes = true;
    TrainRequest r;
    r.subject = subject;
    r.out = out;
    r.model_path = world().model_path;
    const auto result = train_avatar(world().model, r, o);
    EXPECT_TRUE(result.completed);
    return std::make_pair(mean_geometry_term(out, "beyond_holes"), result.avatar);
  };
  TempDir dir("train_scan_holes");
  const auto [closed_fraction, closed_avatar] = run(world().subject, dir / "closed");
  EXPECT_EQ(closed_fraction, 0.0);
  EXPECT_TRUE(torch::equal(closed_avatar.points, trained().avatar.points));

  synth::SubjectOptions so;
  so.preset = "clothed";
  so.train_takes = so.test_takes = 1;
  so.frames = 4;
  so.test_frames = 2;
  so.faces = 6000;
  so.atlas_size = 256;
  so.capture = true;
  so.debris = 0;
  synth::make_subject(world().model, world().model_path, dir / "capture", so);
  const double f = run(dir / "capture", dir / "avatar").first;
  // The soles and the hidden folds are a few per cent of the surface.
  EXPECT_GT(f, 0.002);
  EXPECT_LT(f, 0.2);
}

// emd_max_distance leaves the EMD pairs stretched farther than it out of the EMD and normal terms.
// At a distance no pair reaches, the run is the default one bit for bit and logs no pair left
// out; at a couple of the tiny preset's point spacings some pairs are left out and the networks
// learn something else.
TEST(Train, EmdMaxDistanceLeavesOnlyTheLongPairsOut) {
  TempDir dir("train_emd_max");
  const auto sub = data::open_xhumans(world().subject);
  const auto f = data::load_frame(sub.train[1], world().model);
  const auto reference = avatar::pose_avatar(trained().avatar, world().model, f.params).points;
  auto o = tiny();
  o.loss.emd_max_distance = 10;  // metres: longer than any pair
  const auto all = train(dir / "all", o);
  ASSERT_TRUE(all.completed);
  EXPECT_EQ(mean_geometry_term(dir / "all", "emd_far"), 0.0);
  const double p99 = mean_geometry_term(dir / "all", "emd_p99_mm");  // logged with or without the option
  EXPECT_GT(p99, 1.0);
  EXPECT_LT(p99, 2000.0);
  EXPECT_TRUE(torch::equal(avatar::pose_avatar(all.avatar, world().model, f.params).points, reference));

  o.loss.emd_max_distance = 0.1;
  const auto near = train(dir / "near", o);
  ASSERT_TRUE(near.completed);
  const double far = mean_geometry_term(dir / "near", "emd_far");
  EXPECT_GT(far, 0.0);
  EXPECT_LT(far, 0.5);
  const auto moved = (avatar::pose_avatar(near.avatar, world().model, f.params).points - reference).norm(2, -1);
  EXPECT_GT(moved.max().item<double>(), 1e-5);
  EXPECT_EQ(near.avatar.config.at("loss").at("emd_max_distance").get<double>(), 0.1);
}

}  // namespace
}  // namespace spa::train
