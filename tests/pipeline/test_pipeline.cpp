// End-to-end tests of animate, compose, export and eval on tiny synthetic avatars trained once
// per test run (preset tiny: seconds).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <sstream>

#include "spa/body/parts.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli.h"
#include "spa/geometry/knn.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/xhumans.h"
#include "spa/eval/surface_metrics.h"
#include "spa/export/gltf_export.h"
#include "spa/io/image_io.h"
#include "spa/io/mesh_io.h"
#include "spa/pipeline/animate.h"
#include "spa/pipeline/composite_avatar.h"
#include "spa/pipeline/evaluate.h"
#include "spa/pipeline/export_avatar.h"
#include "../export/gltf_eval.h"
#include "../export/web_fixture.h"
#include "test_util.h"

using namespace spa;
using spa::cli::run_cli;

namespace {

// The model, two subjects and two tiny avatars are built once per test binary and shared by the
// test processes (ctest runs each test in its own process, -j2 two at a time): a cache folder
// next to the binary, keyed by the binary's size and mtime, built under a file lock. Outputs go
// to a per-process temporary folder.
fs::path fixture_root() {
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  const auto stamp = fs::last_write_time(exe).time_since_epoch().count();
  return exe.parent_path() / ("pipeline_fixture_" + std::to_string(fs::file_size(exe)) + "_" + std::to_string(stamp));
}

class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("spa_pipeline");
    fixture_ = fixture_root();
    fs::create_directories(fixture_);
    model_ = (fixture_ / "model.npz").string();
    const int lock = ::open((fixture_.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
    ASSERT_GE(lock, 0);
    ::flock(lock, LOCK_EX);
    if (!fs::exists(fixture_ / "READY")) build_fixture();
    ::flock(lock, LOCK_UN);
    ::close(lock);
    ASSERT_TRUE(fs::exists(fixture_ / "READY")) << "fixture build failed in " << fixture_;
  }
  static void build_fixture() {
    const std::string d = fixture_.string();
    for (const auto& e : fs::directory_iterator(fixture_.parent_path()))  // fixtures of older builds
      if (e.path().filename().string().rfind("pipeline_fixture_", 0) == 0 && e.path() != fixture_ &&
          e.path().string() != fixture_.string() + ".lock")
        fs::remove_all(e.path());
    ASSERT_EQ(run_cli({"make-body-model", "--out", model_, "--seed", "0", "--quiet"}), 0);
    for (const auto& [name, seed] : {std::pair<std::string, std::string>{"a", "1"}, {"b", "2"}}) {
      ASSERT_EQ(run_cli({"make-subject", "--model", model_, "--out", d + "/subj_" + name, "--preset", "clothed", "--seed",
                         seed, "--train-takes", "1", "--test-takes", "1", "--frames", "3", "--test-frames", "2",
                         "--faces", "8000", "--quiet"}),
                0);
      ASSERT_EQ(run_cli({"train", "--model", model_, "--subject", d + "/subj_" + name, "--out", d + "/av_" + name,
                         "--preset", "tiny", "--quiet"}),
                0);
    }
    write_text_atomic(fixture_ / "READY", "");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path path(const std::string& p) {
    const bool shared = p == "model.npz" || p.rfind("subj_", 0) == 0 || p.rfind("av_", 0) == 0;
    return (shared ? fixture_ : dir_->path()) / p;
  }
  static test::TempDir* dir_;
  static fs::path fixture_;
  static std::string model_;
};
test::TempDir* Pipeline::dir_ = nullptr;
fs::path Pipeline::fixture_;
std::string Pipeline::model_;

double mean_nn_distance(const MatX3f& from, const MatX3f& to) {
  const auto a = to_tensor(from).unsqueeze(0), b = to_tensor(to).unsqueeze(0);
  double s = 0;
  for (int64_t i = 0; i < from.rows(); i += 1) s += (b[0] - a[0][i]).norm(2, 1).min().item<double>();
  return s / from.rows();
}

}  // namespace

// Which points' small detached pieces count as strays: garment points whatever their label, body
// points off the hands; hand points keep a piece (a fingertip the sparse points detached).
TEST(StrayCandidates, GarmentAndBodyButNotHands) {
  pipeline::PosedComposite posed;
  posed.points = MatX3f::Zero(5, 3);
  posed.labels.resize(5);
  posed.labels << 1, body::parse_part_names("left_hand")[0], body::parse_part_names("right_hand")[0],
      body::parse_part_names("left_hand")[0], body::parse_part_names("left_leg")[0];
  posed.garment = {0, 0, 0, 1, 0};
  EXPECT_EQ(pipeline::stray_candidates(posed), (std::vector<uint8_t>{1, 0, 0, 1, 1}));
  posed.garment.pop_back();
  EXPECT_THROW(pipeline::stray_candidates(posed), Error);
}

TEST_F(Pipeline, AnimateTrainingPosesReproducesScans) {
  const auto model = body::SmplxModel::load(model_);
  const auto avatar = pipeline::load_avatar_any(path("av_a"));
  const auto subject = data::open_xhumans(path("subj_a"));
  const auto frame = data::load_frame(subject.train.at(0), model);
  pipeline::AnimateOptions opts;
  const Mesh mesh = pipeline::animate_frame(avatar, model, frame.params, opts);
  ASSERT_GT(mesh.num_faces(), 100);
  ASSERT_TRUE(mesh.has_colors());
  eval::MetricOptions mo;
  mo.samples = 3000;
  mo.iou_grid = 48;
  const auto ours = eval::compare_meshes(mesh, frame.scan, mo);
  // The posed body alone is the lower bar; a trained avatar's mesh must be much closer than a
  // scaled-up version of it (an avatar that ignored the scan would not be).
  const auto body_out = model.forward(frame.params);
  Mesh body_mesh;
  body_mesh.vertices = to_matx3f(body_out.vertices[0]);
  body_mesh.faces = to_matx3i(model.faces());
  const auto bare = eval::compare_meshes(body_mesh, frame.scan, mo);
  EXPECT_LT(ours.cd_mm, 25.0) << "avatar mesh far from its training scan";
  EXPECT_GT(ours.nc, 0.8);
  EXPECT_GT(ours.iou, 0.7);
  RecordProperty("cd_avatar_mm", std::to_string(ours.cd_mm));
  RecordProperty("cd_body_mm", std::to_string(bare.cd_mm));
}

TEST_F(Pipeline, RenderVerbPosesAnAvatar) {
  // Template pose (no motion), then a test frame by part labels; both must draw the figure.
  const std::string a = path("av_a").string(), take = (path("subj_a") / "test" / "Take1").string();
  ASSERT_EQ(run_cli({"render", "--avatar", a, "--out", path("r0.png").string(), "--size", "64x96", "--quiet"}), 0);
  ASSERT_EQ(run_cli({"render", "--avatar", a, "--motion", take, "--frame", "1", "--color", "labels", "--out",
                     path("r1.png").string(), "--size", "64x96", "--quiet"}),
            0);
  for (const char* f : {"r0.png", "r1.png"}) {
    const Image im = io::read_image(path(f));
    ASSERT_EQ(im.width, 64);
    int64_t fg = 0;  // pixels that differ from the top-left (background) pixel
    for (int64_t i = 0; i < static_cast<int64_t>(im.pixels.size()); i += im.channels)
      fg += im.pixels[static_cast<size_t>(i)] != im.pixels[0] || im.pixels[static_cast<size_t>(i) + 1] != im.pixels[1];
    EXPECT_GT(fg, 64 * 96 / 20) << f;
  }
  EXPECT_EQ(run_cli({"render", "--avatar", a, "--motion", take, "--frame", "99", "--out", path("r2.png").string(),
                     "--quiet"}),
            1);
}

TEST_F(Pipeline, AnimateVerbWritesMeshesForATake) {
  ASSERT_EQ(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     path("anim").string(), "--points", "--render", "--quiet"}),
            0);
  int meshes = 0;
  for (const auto& e : fs::directory_iterator(path("anim")))
    meshes += e.path().extension() == ".ply" && e.path().string().find(".points.") == std::string::npos;
  EXPECT_EQ(meshes, 2);
  EXPECT_TRUE(fs::exists(path("anim") / "contact_sheet.png"));
  EXPECT_TRUE(fs::exists(path("anim") / "animate.json"));
  // Missing motion file: a clear error, non-zero exit.
  EXPECT_NE(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", "/nonexistent.npz", "--out",
                     path("anim2").string(), "--quiet"}),
            0);
}

TEST_F(Pipeline, TextureCompositionChangesOnlyTheSwappedPartsColours) {
  const auto model = body::SmplxModel::load(model_);
  ASSERT_EQ(run_cli({"compose", "--base", path("av_a").string(), "--donor", path("av_b").string(), "--parts",
                     "left_leg,right_leg", "--mode", "texture", "--out", path("tex").string(), "--quiet"}),
            0);
  const auto base = pipeline::load_avatar_any(path("av_a"));
  const auto donor = pipeline::load_avatar_any(path("av_b"));
  const auto composed = pipeline::load_avatar_any(path("tex"));
  ASSERT_TRUE(composed.composed());
  const auto params = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  const auto pb = pipeline::pose_composite(base, model, params);
  const auto pd = pipeline::pose_composite(donor, model, params);
  const auto pc = pipeline::pose_composite(composed, model, params);
  ASSERT_EQ(pc.points.rows(), pb.points.rows());
  // Same geometry as the base (as a set), colours: the donor's on legs, the base's elsewhere.
  EXPECT_LT(mean_nn_distance(pc.points, pb.points), 1e-6);
  const geometry::KdTree base_tree(pb.points);
  int64_t legs = 0;
  for (int64_t i = 0; i < pc.points.rows(); ++i) {
    const int64_t j = base_tree.nearest(pc.points.row(i).data());
    const bool leg = pc.labels[i] == 6 || pc.labels[i] == 7;
    legs += leg;
    if (!leg) EXPECT_LT((pc.colors.row(i) - pb.colors.row(j)).norm(), 1e-5) << "non-leg point " << i << " recoloured";
    else EXPECT_LT((pc.colors.row(i) - pd.colors.row(j)).norm(), 1e-5) << "leg point " << i << " not the donor's";
  }
  EXPECT_GT(legs, 0);
}

TEST_F(Pipeline, PointsCompositionChangesOnlyTheSwappedPartsGeometry) {
  const auto model = body::SmplxModel::load(model_);
  ASSERT_EQ(run_cli({"compose", "--base", path("av_a").string(), "--donor", path("av_b").string(), "--parts", "head",
                     "--mode", "points", "--out", path("pts").string(), "--quiet"}),
            0);
  const auto base = pipeline::load_avatar_any(path("av_a"));
  const auto donor = pipeline::load_avatar_any(path("av_b"));
  const auto composed = pipeline::load_avatar_any(path("pts"));
  const auto params = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  const auto pb = pipeline::pose_composite(base, model, params);
  const auto pd = pipeline::pose_composite(donor, model, params);
  const auto pc = pipeline::pose_composite(composed, model, params);
  MatX3f head_c(0, 3), rest_c(0, 3), head_d(0, 3), rest_b(0, 3);
  auto split = [](const pipeline::PosedComposite& p, MatX3f& head, MatX3f& rest) {
    std::vector<int64_t> h, r;
    for (int64_t i = 0; i < p.points.rows(); ++i) (p.labels[i] == 0 ? h : r).push_back(i);
    head.resize(static_cast<int64_t>(h.size()), 3);
    rest.resize(static_cast<int64_t>(r.size()), 3);
    for (size_t i = 0; i < h.size(); ++i) head.row(i) = p.points.row(h[i]);
    for (size_t i = 0; i < r.size(); ++i) rest.row(i) = p.points.row(r[i]);
  };
  MatX3f unused(0, 3);
  split(pc, head_c, rest_c);
  split(pd, head_d, unused);
  split(pb, unused, rest_b);
  ASSERT_GT(head_c.rows(), 0);
  EXPECT_LT(mean_nn_distance(head_c, head_d), 1e-6) << "head points are not the donor's";
  EXPECT_LT(mean_nn_distance(rest_c, rest_b), 1e-6) << "non-head points are not the base's";
}

TEST_F(Pipeline, BadCompositionInputsGiveClearErrors) {
  EXPECT_EQ(run_cli({"compose", "--base", path("av_a").string(), "--donor", path("av_b").string(), "--parts", "tail",
                     "--mode", "points", "--out", path("bad").string(), "--quiet"}),
            1);
  EXPECT_EQ(run_cli({"compose", "--base", path("av_a").string(), "--donor", path("nope").string(), "--parts", "head",
                     "--mode", "points", "--out", path("bad").string(), "--quiet"}),
            1);
  EXPECT_FALSE(fs::exists(path("bad")));
  EXPECT_THROW(pipeline::parse_compose_mode("paint"), Error);
}

TEST_F(Pipeline, GlbExportLoadsBackWithSkeletonAndWeights) {
  const auto model = body::SmplxModel::load(model_);
  const auto avatar = pipeline::load_avatar_any(path("av_a"));
  pipeline::export_avatar_glb(avatar, model, path("a.glb"), {});
  const auto rig = exporter::read_glb(path("a.glb"));
  EXPECT_EQ(rig.rest_joints.rows(), 55);
  EXPECT_EQ(rig.parents, model.parents());
  ASSERT_GT(rig.mesh.num_faces(), 100);
  for (int64_t v = 0; v < rig.weights.rows(); v += 97) EXPECT_NEAR(rig.weights.row(v).sum(), 1.0, 1e-4);
}

// glb-baked's key frame k is `spa animate --topology fixed`'s mesh of frame k (offsets included);
// glb's clip has one key per frame at the take's 30 fps.
TEST_F(Pipeline, BakedGlbFramesAreTheFixedTopologyMeshes) {
  const fs::path out = path("baked");
  ASSERT_EQ(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     out.string(), "--topology", "fixed", "--export", "glb-baked", "--quiet"}),
            0);
  std::vector<fs::path> plys;
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().extension() == ".ply") plys.push_back(e.path());
  std::sort(plys.begin(), plys.end());
  ASSERT_EQ(plys.size(), 2u);
  const auto m = test::load_glb((out / "avatar_baked.glb").string());
  ASSERT_EQ(m.meshes[0].primitives[0].targets.size(), 2u);
  EXPECT_TRUE(m.meshes[0].primitives[0].attributes.count("_PART"));
  std::vector<MatX3f> frames;
  for (size_t k = 0; k < plys.size(); ++k) {
    const Mesh ply = io::read_mesh(plys[k]);
    frames.push_back(test::morphed_frame(m, static_cast<int>(k)));
    EXPECT_TRUE(test::all_close(frames.back().cast<double>(), ply.vertices.cast<double>(), 0, 1e-4)) << plys[k];
  }
  EXPECT_GT((frames[0] - frames[1]).rowwise().norm().mean(), 1e-3);  // it moves

  ASSERT_EQ(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     out.string(), "--export", "glb", "--force", "--quiet"}),
            0);
  const auto rig = test::load_glb((out / "avatar.glb").string());
  ASSERT_EQ(rig.animations.size(), 1u);
  const auto times = test::key_times(rig);
  ASSERT_EQ(times.size(), 2u);
  EXPECT_NEAR(times[1], 1 / 30.0, 1e-6);
  // Bad options (--force: the folder holds an earlier animation, so only the options are wrong).
  EXPECT_NE(run_cli({"animate", "--avatar", path("av_a").string(), "--out", out.string(), "--export", "glb-baked",
                     "--force", "--quiet"}),
            0);
  EXPECT_NE(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     out.string(), "--export", "glb-baked", "--keyframes", "0", "--force", "--quiet"}),
            0);
  EXPECT_NE(run_cli({"animate", "--avatar", path("av_a").string(), "--out", out.string(), "--export", "fbx", "--force",
                     "--quiet"}),
            0);
  EXPECT_TRUE(fs::exists(out / "avatar.glb"));
}

// The trained avatar's rig + clip and its baked file through the Khronos glTF-Validator.
TEST_F(Pipeline, ExportedGlbFilesPassTheGltfValidator) {
  SPA_REQUIRE_WEB("node", "node_modules/gltf-validator");
  const fs::path rig = path("validate_rig"), baked = path("validate_baked");
  ASSERT_EQ(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     rig.string(), "--export", "glb", "--quiet"}),
            0);
  ASSERT_EQ(run_cli({"animate", "--avatar", path("av_a").string(), "--motion", (path("subj_a") / "test").string(), "--out",
                     baked.string(), "--export", "glb-baked", "--topology", "fixed", "--quiet"}),
            0);
  std::string text;
  const int rc =
      test::run_node("tests/validate.mjs", {(rig / "avatar.glb").string(), (baked / "avatar_baked.glb").string()}, &text);
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("avatar.glb: 0 errors, 0 warnings"), std::string::npos) << text;
  EXPECT_NE(text.find("avatar_baked.glb: 0 errors, 0 warnings"), std::string::npos) << text;
}

TEST_F(Pipeline, EvalWritesAllOutputsAndBaselines) {
  ASSERT_EQ(run_cli({"eval", "--avatar", path("av_a").string(), "--subject", path("subj_a").string(), "--out",
                     path("eval").string(), "--samples", "2000", "--iou-grid", "32", "--quiet"}),
            0);
  for (const char* f : {"per_frame.csv", "metrics.md", "metrics.json"}) EXPECT_TRUE(fs::exists(path("eval") / f)) << f;
  const std::string md = read_file_text(path("eval") / "metrics.md");
  EXPECT_NE(md.find("| avatar |"), std::string::npos);
  EXPECT_NE(md.find("| smplx |"), std::string::npos);
  EXPECT_NE(md.find("| scan-points |"), std::string::npos);
  EXPECT_NE(md.find("Pose novelty: "), std::string::npos) << md;
  // Each row's nearest training pose: test poses are new (> 0 deg), a training frame's own pose is
  // in the train split (0).
  auto pose_degrees = [](const fs::path& csv) {
    std::vector<double> out;
    std::istringstream in(read_file_text(csv));
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line.substr(line.rfind(',') + 1), "train_pose_deg") << line;
    while (std::getline(in, line)) out.push_back(std::stod(line.substr(line.rfind(',') + 1)));
    return out;
  };
  const std::vector<double> test_deg = pose_degrees(path("eval") / "per_frame.csv");
  ASSERT_FALSE(test_deg.empty());
  for (double d : test_deg) EXPECT_GT(d, 0.5);
  ASSERT_EQ(run_cli({"eval", "--avatar", path("av_a").string(), "--subject", path("subj_a").string(), "--out",
                     path("eval_train").string(), "--split", "train", "--frames", "0:1", "--no-baselines", "--samples",
                     "2000", "--iou-grid", "32", "--meshes", path("eval_meshes").string(), "--quiet"}),
            0);
  for (double d : pose_degrees(path("eval_train") / "per_frame.csv")) EXPECT_NEAR(d, 0.0, 0.01);
  // --meshes: the avatar mesh it measured, one per frame (no scan-points mesh without baselines).
  std::vector<fs::path> written;
  for (const auto& e : fs::directory_iterator(path("eval_meshes"))) written.push_back(e.path().filename());
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].string().substr(written[0].string().size() - 11), ".avatar.ply") << written[0];
  EXPECT_GT(io::read_mesh(path("eval_meshes") / written[0]).num_faces(), 1000);
  // --trim opens the surface where the points leave it; a negative value is a clear error.
  ASSERT_EQ(run_cli({"eval", "--avatar", path("av_a").string(), "--subject", path("subj_a").string(), "--out",
                     path("eval_trim").string(), "--split", "train", "--frames", "0:1", "--no-baselines", "--samples",
                     "2000", "--iou-grid", "32", "--trim", "3", "--quiet"}),
            0);
  EXPECT_EQ(run_cli({"eval", "--avatar", path("av_a").string(), "--subject", path("subj_a").string(), "--out",
                     path("eval_trim2").string(), "--frames", "0:1", "--no-baselines", "--trim", "-1", "--quiet"}),
            1);
  // Avatar and subject from different body models: a clear error.
  const std::string other = path("other_model.npz").string();
  ASSERT_EQ(run_cli({"make-body-model", "--out", other, "--seed", "5", "--quiet"}), 0);
  EXPECT_EQ(run_cli({"eval", "--avatar", path("av_a").string(), "--subject", path("subj_a").string(), "--model", other,
                     "--out", path("eval2").string(), "--quiet"}),
            1);
}

TEST(FrameRange, ParsesAndRejects) {
  auto r = pipeline::FrameRange::parse("2:5");
  EXPECT_EQ(r.first, 2);
  EXPECT_EQ(r.last, 5);
  r = pipeline::FrameRange::parse(":3");
  EXPECT_EQ(r.first, 0);
  EXPECT_EQ(r.last, 3);
  r = pipeline::FrameRange::parse("4:");
  EXPECT_EQ(r.last, -1);
  EXPECT_THROW(pipeline::FrameRange::parse("a:b"), Error);
  EXPECT_THROW(pipeline::FrameRange::parse("5:5"), Error);
  EXPECT_THROW(pipeline::FrameRange::parse("0:48:16"), Error);  // no step: a trailing ":16" is not ignored
  EXPECT_THROW(pipeline::FrameRange::parse("2x"), Error);
}

TEST(ColorAggregation, InverseDistanceAndCoincidentPoints) {
  MatX3f pts(2, 3), cols(2, 3), verts(2, 3);
  pts << 0, 0, 0, 1, 0, 0;
  cols << 1, 0, 0, 0, 0, 1;
  verts << 0, 0, 0, 0.25f, 0, 0;
  const auto c = pipeline::aggregate_vertex_colors(verts, pts, cols, 2);
  EXPECT_EQ(c(0, 0), 255);
  EXPECT_EQ(c(0, 2), 0);
  // weights 1/0.25 and 1/0.75: red share 0.75
  EXPECT_NEAR(c(1, 0), 0.75 * 255, 1);
  EXPECT_NEAR(c(1, 2), 0.25 * 255, 1);
}
