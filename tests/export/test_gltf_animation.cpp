// Animated and baked glTF on the synthetic body model (no training): a player's reading of the
// file (gltf_eval.h, independent of spa's writer) must reproduce spa's own LBS (animation clip)
// and the exact positions (morph targets) at every key frame.
#include <gtest/gtest.h>

#include <cmath>

#include "gltf_eval.h"
#include "../../apps/cli/demo_report.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/avatar/skinning.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/amass.h"
#include "spa/io/image_io.h"
#include "spa/io/npz.h"
#include "spa/export/gltf_baked.h"
#include "spa/export/gltf_export.h"
#include "spa/pipeline/export_avatar.h"
#include "spa/pipeline/motion_source.h"
#include "spa/render/renderer.h"
#include "spa/synth/synthetic_model.h"
#include "test_util.h"
#include "web_fixture.h"

using namespace spa;

namespace {

const body::SmplxModel& model() {
  static const body::SmplxModel m = [] {
    synth::SyntheticModelOptions o;
    o.target_vertices = 3000;
    return body::SmplxModel::from_npz(synth::make_synthetic_model(o), "synthetic(3000)");
  }();
  return m;
}

// T random poses (hands, jaw and eyes too) with a walking root translation.
std::vector<body::SmplxParams> random_motion(int64_t T, uint64_t seed) {
  torch::manual_seed(seed);
  std::vector<body::SmplxParams> out;
  for (int64_t t = 0; t < T; ++t) {
    auto p = body::SmplxParams::zeros(1, model().num_betas(), model().num_expression());
    p.global_orient = 0.6f * torch::randn({1, 3});
    p.body_pose = 0.4f * torch::randn({1, 63});
    p.jaw_pose = 0.2f * torch::randn({1, 3});
    p.left_hand_pose = 0.3f * torch::randn({1, 45});
    p.right_hand_pose = 0.3f * torch::randn({1, 45});
    p.transl = torch::tensor({0.3f * t, 0.05f * t, -0.2f * t}).reshape({1, 3});
    out.push_back(p);
  }
  return out;
}

// The body model's shaped rest mesh, skinned with its own weights, as the rig.
exporter::RiggedMesh body_rig(const torch::Tensor& betas) {
  auto rest = body::SmplxParams::zeros(1, model().num_betas(), model().num_expression());
  rest.betas = betas.reshape({1, -1});
  const auto out = model().forward(rest);
  exporter::RiggedMesh rig;
  rig.mesh = model().template_mesh();
  rig.mesh.vertices = to_matx3f(out.v_shaped[0]);
  rig.mesh.normals = per_vertex_normals(rig.mesh.vertices, rig.mesh.faces);
  rig.mesh.colors = MatX3u8::Constant(rig.mesh.num_vertices(), 3, 180);
  rig.part_labels = rig.mesh.labels;
  rig.mesh.labels.resize(0);
  const auto w = model().lbs_weights().to(torch::kFloat32).contiguous();
  rig.weights = Eigen::Map<const MatXf>(w.data_ptr<float>(), w.size(0), w.size(1));
  rig.rest_joints = to_matx3f(out.rest_joints[0]);
  rig.parents = model().parents();
  return rig;
}

// spa's LBS of the rig's vertices (rest = identity bones) to pose p, with p's translation.
MatX3f spa_lbs(const exporter::RiggedMesh& rig, const MatXf& weights, const body::SmplxParams& p,
               const torch::Tensor& betas) {
  torch::NoGradGuard no_grad;
  const auto bones = avatar::subject_bone_transforms(model(), p, betas);
  const auto W = torch::from_blob(const_cast<float*>(weights.data()), {weights.rows(), weights.cols()}).clone();
  const auto s = avatar::skin_points(to_tensor(rig.mesh.vertices), {}, W, bones);
  return to_matx3f((s.points[0] + p.transl.to(torch::kFloat32)).contiguous());
}

}  // namespace

TEST(GltfAnimation, ClipFrameKSkinsLikeSpaLbs) {
  test::TempDir dir;
  const auto betas = 0.5f * torch::randn({model().num_betas()});
  const auto rig = body_rig(betas);
  const auto motion = random_motion(6, 7);
  const auto clip = pipeline::motion_clip(model(), betas, motion, 24.0);
  const auto path = dir / "anim.glb";
  exporter::write_glb(path, rig, &clip);
  const auto back = exporter::read_glb(path);  // the top-4 weights glTF carries
  const auto m = test::load_glb(path.string());
  ASSERT_EQ(m.animations.size(), 1u);
  EXPECT_EQ(m.animations[0].channels.size(), 56u);  // 55 rotations + the root translation
  const auto times = test::key_times(m);
  ASSERT_EQ(times.size(), motion.size());
  for (size_t k = 0; k < motion.size(); ++k) {
    EXPECT_NEAR(times[k], k / 24.0, 1e-6);
    const MatX3f player = test::skinned_frame(m, static_cast<int>(k));
    const MatX3f spa = spa_lbs(rig, back.weights, motion[k], betas);
    EXPECT_TRUE(test::all_close(player.cast<double>(), spa.cast<double>(), 0, 1e-4)) << "frame " << k;
  }
  // The clip really moves the body: frames 0 and 5 are far apart.
  EXPECT_GT((test::skinned_frame(m, 0) - test::skinned_frame(m, 5)).rowwise().norm().mean(), 0.1);
}

TEST(GltfAnimation, JointNamesAreSmplxAndPartsAreWritten) {
  test::TempDir dir;
  const auto betas = torch::zeros({model().num_betas()});
  const auto rig = body_rig(betas);
  const auto clip = pipeline::motion_clip(model(), betas, random_motion(2, 3), 30.0);
  exporter::write_glb(dir / "a.glb", rig, &clip);
  const auto m = test::load_glb((dir / "a.glb").string());
  for (int j = 0; j < 55; ++j) EXPECT_EQ(m.nodes[m.skins[0].joints[j]].name, exporter::smplx_joint_names()[j]);
  EXPECT_TRUE(m.meshes[0].primitives[0].attributes.count("_PART"));
}

TEST(GltfAnimation, RejectsAClipOfTheWrongSize) {
  test::TempDir dir;
  const auto betas = torch::zeros({model().num_betas()});
  const auto rig = body_rig(betas);
  auto clip = pipeline::motion_clip(model(), betas, random_motion(2, 3), 30.0);
  clip.rotations.pop_back();
  EXPECT_THROW(exporter::write_glb(dir / "a.glb", rig, &clip), Error);
  EXPECT_FALSE(fs::exists(dir / "a.glb"));
  clip = pipeline::motion_clip(model(), betas, random_motion(2, 3), 30.0);
  clip.fps = 0;
  EXPECT_THROW(exporter::write_glb(dir / "a.glb", rig, &clip), Error);
}

namespace {
// Key frames: the body model's posed vertices (pose correctives included) of a motion.
exporter::BakedMesh body_baked(const std::vector<body::SmplxParams>& motion, float spread) {
  const auto rig = body_rig(torch::zeros({model().num_betas()}));
  exporter::BakedMesh b;
  b.mesh = rig.mesh;
  b.part_labels = rig.part_labels;
  for (size_t k = 0; k < motion.size(); ++k) {
    auto p = motion[k];
    p.transl = spread * p.transl;
    b.keys.push_back(to_matx3f(model().forward(p).vertices[0]));
    b.times.push_back(k / 30.0);
  }
  return b;
}
}  // namespace

TEST(GltfBaked, KeyFrameKIsTheBakedPositions) {
  test::TempDir dir;
  for (float spread : {1.0f, 8.0f}) {  // 8: 12 m of travel, too far for int16 at 5e-5 m: floats
    const auto b = body_baked(random_motion(4, 11), spread);
    const auto path = dir / "baked.glb";
    const auto report = exporter::write_baked_glb(path, b);
    EXPECT_EQ(report.quantised, spread == 1.0f) << "spread " << spread << " step " << report.step;
    const auto m = test::load_glb(path.string());
    ASSERT_EQ(m.meshes[0].primitives[0].targets.size(), b.keys.size());
    for (size_t k = 0; k < b.keys.size(); ++k)
      EXPECT_TRUE(test::all_close(test::morphed_frame(m, static_cast<int>(k)).cast<double>(), b.keys[k].cast<double>(),
                                  0, 1e-4))
          << "key " << k << " spread " << spread;
  }
}

TEST(GltfBaked, RejectsInconsistentKeys) {
  test::TempDir dir;
  auto b = body_baked(random_motion(2, 1), 1.0f);
  b.times = {0.0, 0.0};
  EXPECT_THROW(exporter::write_baked_glb(dir / "b.glb", b), Error);
  b = body_baked(random_motion(2, 1), 1.0f);
  b.keys[1] = b.keys[1].topRows(10);
  EXPECT_THROW(exporter::write_baked_glb(dir / "b.glb", b), Error);
  EXPECT_FALSE(fs::exists(dir / "b.glb"));
}

// Both kinds of file through the Khronos glTF-Validator (web/, npm ci): 0 errors, 0 warnings.
TEST(GltfValidator, AnimatedAndBakedFilesAreValid) {
  SPA_REQUIRE_WEB("node", "node_modules/gltf-validator");
  test::TempDir dir;
  const auto betas = torch::zeros({model().num_betas()});
  const auto clip = pipeline::motion_clip(model(), betas, random_motion(3, 5), 30.0);
  exporter::write_glb(dir / "anim.glb", body_rig(betas), &clip);
  exporter::write_baked_glb(dir / "baked.glb", body_baked(random_motion(3, 5), 1.0f));
  std::string out;
  const int rc = test::run_node("tests/validate.mjs", {(dir / "anim.glb").string(), (dir / "baked.glb").string()}, &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("anim.glb: 0 errors, 0 warnings"), std::string::npos) << out;
  EXPECT_NE(out.find("baked.glb: 0 errors, 0 warnings"), std::string::npos) << out;
}

TEST(GltfAnimation, FrameRateIsAmassMocapRateElse30) {
  test::TempDir dir;
  const auto motion = random_motion(3, 2);
  data::write_amass_npz(dir / "seq_stageii.npz", body::SmplxParams::cat(motion), model(), 60.0);
  EXPECT_DOUBLE_EQ(pipeline::motion_frame_rate(dir / "seq_stageii.npz"), 60.0);
  EXPECT_DOUBLE_EQ(pipeline::motion_frame_rate(dir.path()), 30.0);
  io::NpzMap z = io::read_npz(dir / "seq_stageii.npz");
  const double bad = -1;
  z["mocap_frame_rate"] = io::make_npy<double>({}, &bad);
  io::write_npz(dir / "bad.npz", z);
  EXPECT_THROW(pipeline::motion_frame_rate(dir / "bad.npz"), Error);
}

// spa's own render (200 x 200, grey) of `mesh` with the vertices of poses[k] for each k in
// `frames`, from one camera framing every pose, as browser.mjs's --match file: the camera, the size
// and one 0/1 silhouette string per frame, row 0 at the top.
static void write_match(const fs::path& path, const Mesh& mesh, const std::vector<MatX3f>& poses, const std::vector<int>& frames) {
  render::RenderOptions ro;
  ro.width = ro.height = 200;
  ro.alpha = true;
  ro.color = "grey";
  for (const auto& p : poses)
    for (int64_t v = 0; v < p.rows(); ++v) ro.frame_box.extend(Eigen::Vector3f(p.row(v).transpose()));
  const auto cam = render::render_camera(ro.frame_box, ro);
  const float fov = 2 * std::atan(cam.tan_half_fov_y) * 180 / static_cast<float>(M_PI);
  Json match;
  match["cam"] = fmt::format("{},{},{},{},{},{},{},{},{},{}", cam.eye.x(), cam.eye.y(), cam.eye.z(), cam.forward.x(),
                             cam.forward.y(), cam.forward.z(), cam.up.x(), cam.up.y(), cam.up.z(), fov);
  match["size"] = fmt::format("{}x{}", ro.width, ro.height);
  match["frames"] = Json::array();
  for (int k : frames) {
    Mesh m = mesh;
    m.vertices = poses.at(k);
    const Image img = render::render_mesh(m, ro);
    std::string mask;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) mask += img.at(x, y)[3] >= 128 ? '1' : '0';
    match["frames"].push_back({{"frame", k}, {"mask", mask}});
  }
  write_json_file(path, match);
}

// The viewer in Debian's chromium (web/tests/browser.mjs): `spa view` serves a baked file and an
// animated rig side by side; the clip plays, the avatar moves, part mode recolours, no console
// errors, and the baked avatar's silhouette at frames 0 and 3 matches spa's own render of those
// frames from the same camera (IoU >= 0.9).
TEST(BrowserViewer, PlaysBothFilesAndMatchesSpaRenders) {
  SPA_REQUIRE_WEB("node", "node_modules/playwright-core", "dist/index.html", "/usr/bin/chromium");
  test::TempDir dir;
  const auto betas = torch::zeros({model().num_betas()});
  const auto motion = random_motion(4, 9);
  const auto clip = pipeline::motion_clip(model(), betas, motion, 30.0);
  exporter::write_glb(dir / "anim.glb", body_rig(betas), &clip);
  const auto baked = body_baked(motion, 0.3f);
  exporter::write_baked_glb(dir / "baked.glb", baked);

  write_match(dir / "match.json", baked.mesh, baked.keys, {0, 3});
  std::string out;
  const int rc = test::run_node("tests/browser.mjs", {SPA_CLI_PATH, (dir / "baked.glb").string(),
                                                      (dir / "anim.glb").string(), "--match", (dir / "match.json").string()},
                                &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("browser: OK"), std::string::npos) << out;
  EXPECT_NE(out.find("frame 3 silhouette IoU"), std::string::npos) << out;
}

// spa demo's report.html (cli/demo_report.h) on a demo folder holding the animated rig twice (as
// the avatar and as the try-on) and a metric table: the page has the pictures, the table and the
// viewer embedded on both files; in chromium, served by `spa view report.html`, both viewers load
// and play without console errors, and the first one, seen from spa's render camera, matches spa's
// own LBS pose of frames 0 and 3 (silhouette IoU >= 0.9).
TEST(BrowserViewer, DemoReportEmbedsPlayingViewersThatMatchSpaRenders) {
  SPA_REQUIRE_WEB("node", "node_modules/playwright-core", "dist/index.html", "/usr/bin/chromium");
  test::TempDir dir;
  const auto betas = torch::zeros({model().num_betas()});
  const auto rig = body_rig(betas);
  const auto motion = random_motion(5, 11);
  const auto clip = pipeline::motion_clip(model(), betas, motion, 30.0);
  for (const char* who : {"alice", "alice_wearing_bob"}) {
    fs::create_directories(dir / "animation" / who);
    exporter::write_glb(dir / "animation" / who / "avatar.glb", rig, &clip);
  }
  fs::create_directories(dir / "renders");
  io::write_png(dir / "renders/avatar_labels.png", Image(8, 8, 3));  // the one picture this folder has
  fs::create_directories(dir / "eval/alice");
  write_text_atomic(dir / "eval/alice/metrics.md", "| method | CD all (mm) |\n|---|---|\n| avatar | 1.23 |\n");
  EXPECT_EQ(cli::write_demo_report(dir.path(), "spa demo --out x", test::web_dir() + "/dist"), 2);
  const std::string html = read_file_text(dir / "report.html");
  EXPECT_NE(html.find("<tr><td>avatar</td><td>1.23</td></tr>"), std::string::npos) << html;
  EXPECT_NE(html.find("<img alt=\"parts\" src=\"renders/avatar_labels.png\">"), std::string::npos) << html;
  EXPECT_NE(html.find("(not produced: <code>renders/subject.png</code>)"), std::string::npos) << html;
  EXPECT_NE(html.find("src=\"viewer/index.html?a=../animation/alice_wearing_bob/avatar.glb\""), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "viewer/index.html"));
  EXPECT_NE(read_file_text(dir / "report.md").find("| avatar | 1.23 |"), std::string::npos);

  const auto weights = exporter::read_glb(dir / "animation/alice/avatar.glb").weights;  // the top 4 glTF carries
  std::vector<MatX3f> poses;
  for (const auto& p : motion) poses.push_back(spa_lbs(rig, weights, p, betas));
  write_match(dir / "match.json", rig.mesh, poses, {0, 3});
  std::string out;
  const int rc = test::run_node("tests/browser.mjs", {SPA_CLI_PATH, (dir / "report.html").string(), "--match",
                                                      (dir / "match.json").string()},
                                &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("browser: OK"), std::string::npos) << out;
  EXPECT_NE(out.find("report viewer 2: loaded 1 view(s), 5 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("frame 3 silhouette IoU"), std::string::npos) << out;
}
