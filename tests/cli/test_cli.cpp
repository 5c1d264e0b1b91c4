#include <fmt/format.h>
#include <gtest/gtest.h>

#include "spa/cli/cli.h"

using spa::cli::run_cli;

TEST(Cli, HelpAndVersionSucceed) {
  EXPECT_EQ(run_cli({"--help"}), 0);
  EXPECT_EQ(run_cli({"--version"}), 0);
}

TEST(Cli, UnknownVerbIsUsageError) { EXPECT_EQ(run_cli({"frobnicate"}), 2); }

TEST(Cli, NoArgumentsIsUsageError) { EXPECT_EQ(run_cli({}), 2); }

TEST(Cli, BenchUnknownSuiteIsUsageError) { EXPECT_EQ(run_cli({"bench", "nope"}), 2); }

#include <fstream>

#include "spa/core/fs.h"
#include "spa/io/mesh_io.h"
#include "test_util.h"

TEST(Cli, PoseAndModelInfoOnTheSyntheticModel) {
  spa::test::TempDir dir;
  const std::string model = (dir / "m.npz").string();
  ASSERT_EQ(run_cli({"make-body-model", "--out", model, "--vertices", "3000", "--quiet"}), 0);
  EXPECT_EQ(run_cli({"model-info", model}), 0);
  const std::string params = (dir / "p.json").string();
  std::vector<double> body(63, 0.0);
  body[3 * 17 + 1] = -0.8;  // left elbow (joint 18)
  std::string json = "{\"body_pose\": [";
  for (size_t i = 0; i < body.size(); ++i) json += (i ? "," : "") + std::to_string(body[i]);
  json += "], \"transl\": [0, 1, 0]}";
  spa::write_text_atomic(params, json);
  const std::string out = (dir / "posed.ply").string();
  ASSERT_EQ(run_cli({"pose", "--model", model, "--params", params, "--out", out, "--color-parts"}), 0);
  const auto mesh = spa::io::read_mesh(out);
  EXPECT_GT(mesh.num_faces(), 1000);
  EXPECT_TRUE(mesh.has_colors());
  // transl moves the whole body up by exactly 1 m.
  spa::write_text_atomic(dir / "p0.json", "{\"body_pose\": [" + json.substr(json.find('[') + 1, json.find(']') - json.find('[') - 1) + "]}");
  ASSERT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "p0.json").string(), "--out", (dir / "p0.ply").string()}), 0);
  const auto mesh0 = spa::io::read_mesh(dir / "p0.ply");
  ASSERT_EQ(mesh0.num_vertices(), mesh.num_vertices());
  EXPECT_NEAR((mesh.vertices.col(1) - mesh0.vertices.col(1)).mean(), 1.0, 1e-4);
  EXPECT_NEAR((mesh.vertices.col(0) - mesh0.vertices.col(0)).cwiseAbs().maxCoeff(), 0.0, 1e-4);
  // NaN parameters and missing files are clear errors with exit code 1.
  spa::write_text_atomic(dir / "nan.json", "{\"transl\": [0, NaN, 0]}");
  EXPECT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "nan.json").string(), "--out", out}), 1);
  EXPECT_EQ(run_cli({"pose", "--model", model, "--params", (dir / "none.json").string(), "--out", out}), 1);
  EXPECT_EQ(run_cli({"model-info", (dir / "none.npz").string()}), 1);
}

// --- Sequences: `spa pose` over an AMASS .npz or a folder of params files (issue #23) ---
#include "spa/body/params_io.h"
#include "spa/body/smplx_model.h"
#include "spa/data/amass.h"

TEST(Cli, PoseSequenceEqualsPosingEachFrame) {
  spa::test::TempDir dir;
  const std::string model_path = (dir / "m.npz").string();
  ASSERT_EQ(run_cli({"make-body-model", "--out", model_path, "--vertices", "3000", "--quiet"}), 0);
  const auto model = spa::body::SmplxModel::load(model_path);
  auto params = spa::body::SmplxParams::zeros(3, model.num_betas(), model.num_expression());
  for (int64_t t = 0; t < 3; ++t) {
    params.body_pose[t][3 * 17 + 1] = -0.4 * t;  // the left elbow bends further each frame
    params.global_orient[t][1] = 0.3 * t;
    params.transl[t][0] = 0.1 * t;
  }
  params.betas.fill_(0.5);
  const auto seq = dir / "walk_stageii.npz";
  spa::data::write_amass_npz(seq, params, model);
  ASSERT_EQ(run_cli({"pose", "--model", model_path, "--params", seq.string(), "--out", (dir / "seq").string(),
                     "--batch", "2", "--quiet"}),
            0);
  // The same frames as single params files: one call each, and once more as a folder.
  const auto frames = spa::data::read_amass_npz(seq, model);
  ASSERT_EQ(frames.size(), 3u);
  spa::ensure_writable_dir(dir / "params");
  for (size_t t = 0; t < frames.size(); ++t)
    spa::body::save_params_json(dir / "params" / fmt::format("frame_{:05}.json", t), frames[t]);
  ASSERT_EQ(run_cli({"pose", "--model", model_path, "--params", (dir / "params").string(), "--out",
                     (dir / "folder").string(), "--quiet"}),
            0);
  for (size_t t = 0; t < frames.size(); ++t) {
    const std::string name = fmt::format("frame_{:05}", t);
    const auto single = dir / (name + ".ply");
    ASSERT_EQ(run_cli({"pose", "--model", model_path, "--params", (dir / "params" / (name + ".json")).string(),
                       "--out", single.string(), "--quiet"}),
              0);
    const auto a = spa::io::read_mesh(single), b = spa::io::read_mesh(dir / "seq" / (name + ".ply")),
               c = spa::io::read_mesh(dir / "folder" / (name + ".ply"));
    ASSERT_EQ(a.num_vertices(), b.num_vertices());
    ASSERT_EQ(a.num_vertices(), c.num_vertices());
    EXPECT_LT((a.vertices - b.vertices).cwiseAbs().maxCoeff(), 1e-5f) << name;
    EXPECT_LT((a.vertices - c.vertices).cwiseAbs().maxCoeff(), 1e-5f) << name;
    EXPECT_EQ(a.faces, b.faces);
    EXPECT_EQ(a.labels, b.labels);
  }
  // Frames move: the sequence is not one pose written three times.
  EXPECT_GT((spa::io::read_mesh(dir / "seq" / "frame_00000.ply").vertices -
             spa::io::read_mesh(dir / "seq" / "frame_00002.ply").vertices)
                .cwiseAbs()
                .maxCoeff(),
            0.05f);
  // --frames selects; on a single params file it is a usage mistake reported as an error.
  ASSERT_EQ(run_cli({"pose", "--model", model_path, "--params", seq.string(), "--out", (dir / "one").string(),
                     "--frames", "1:2", "--quiet"}),
            0);
  EXPECT_TRUE(spa::fs::exists(dir / "one" / "frame_00001.ply"));
  EXPECT_FALSE(spa::fs::exists(dir / "one" / "frame_00000.ply"));
  EXPECT_EQ(run_cli({"pose", "--model", model_path, "--params", (dir / "params" / "frame_00000.json").string(),
                     "--out", (dir / "x.ply").string(), "--frames", "0:1"}),
            1);
}

// --- The two programs as processes: build/spa (the front) and build/spa-cli (issue #23) ---
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "spa/cli/verbs.h"
#include "spa/mesh/mesher.h"

namespace {

const std::string kBuild = SPA_BUILD_DIR;
const std::string kFront = kBuild + "/spa";

// Runs `cmd` with /bin/sh; stdout (and stderr if the command redirects it) into *out.
int shell(const std::string& cmd, std::string* out) {
  out->clear();
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof(buf), p)) > 0;) out->append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// CLI11 lists an option's exclusions ("Excludes: --a --b") in the order of a std::set of option
// pointers, i.e. of heap addresses, which differs between processes: compare those lists as sets.
std::string sorted_excludes(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line)) {
    const size_t at = line.find("Excludes:");
    if (at != std::string::npos) {
      std::istringstream rest(line.substr(at + 9));
      std::vector<std::string> names, tail;
      for (std::string word; rest >> word;) (tail.empty() && word.rfind("-", 0) == 0 ? names : tail).push_back(word);
      std::sort(names.begin(), names.end());
      line = line.substr(0, at + 9);
      for (const auto& w : names) line += " " + w;
      for (const auto& w : tail) line += " " + w;
    }
    out += line + "\n";
  }
  return out;
}

}  // namespace

TEST(CliFront, VersionAndHelpWithoutTheFullProgram) {
  // SPA_CLI points at nothing, so these are answered by the front alone (LibTorch never starts).
  const std::string front = "SPA_CLI=/nonexistent/spa-cli " + kFront;
  std::string out;
  EXPECT_EQ(shell(front + " --version", &out), 0);
  EXPECT_EQ(out, "spa " SPA_VERSION "\n");
  EXPECT_EQ(shell(front + " --help", &out), 0);
  EXPECT_NE(out.find("make-body-model"), std::string::npos);
  EXPECT_EQ(shell(front + " pose --help", &out), 0);
  EXPECT_NE(out.find("--params"), std::string::npos);
  EXPECT_EQ(shell(front + " bench startup --help", &out), 0);
  EXPECT_NE(out.find("--python"), std::string::npos);
  EXPECT_EQ(shell(front + " frobnicate 2>/dev/null", &out), 2);
  EXPECT_EQ(shell(front + " 2>/dev/null", &out), 2);
  // Everything else needs the full program: a clear error when it is missing.
  EXPECT_EQ(shell(front + " make-body-model --out m.npz 2>&1", &out), 1);
  EXPECT_NE(out.find("cannot run the full program /nonexistent/spa-cli"), std::string::npos) << out;
}

TEST(CliFront, HelpIsWhatTheVerbsPrint) {
  std::vector<std::vector<std::string>> cases = {{"--help"}};
  for (const auto& verb : spa::cli::verb_names()) cases.push_back({verb, "--help"});
  for (const auto& suite : spa::cli::bench_suite_names()) cases.push_back({"bench", suite, "--help"});
  for (const auto& args : cases) {
    std::string cmd = kFront, front;
    for (const auto& a : args) cmd += " " + a;
    ASSERT_EQ(shell("SPA_CLI=/nonexistent " + cmd, &front), 0) << cmd;
    testing::internal::CaptureStdout();
    EXPECT_EQ(run_cli(args), 0) << cmd;
    EXPECT_EQ(sorted_excludes(front), sorted_excludes(testing::internal::GetCapturedStdout())) << cmd;
  }
}

TEST(CliFront, ForwardsArgumentsAndExitCodes) {
  std::string out;
  EXPECT_EQ(shell("SPA_FRONT_EXEC=1 " + kFront + " model-info /nonexistent/model.npz 2>&1", &out), 1);
  EXPECT_NE(out.find("does not exist"), std::string::npos) << out;
  EXPECT_EQ(shell(kFront + " bench nope 2>/dev/null", &out), 2);
}

TEST(CliFront, OpenMpWaitsPassivelyWithoutAReExec) {
  // libgomp prints its settings at start with OMP_DISPLAY_ENV=verbose; passive waiting is a spin
  // count of 0 (the default spins 300,000 times). The front sets the policy before its exec.
  std::string out;
  shell("env -u OMP_WAIT_POLICY SPA_FRONT_EXEC=1 OMP_DISPLAY_ENV=verbose " + kFront + " model-info /nonexistent.npz 2>&1", &out);
  EXPECT_NE(out.find("GOMP_SPINCOUNT = '0'"), std::string::npos) << out;
  EXPECT_EQ(out.find("OPENMP DISPLAY ENVIRONMENT BEGIN"), out.rfind("OPENMP DISPLAY ENVIRONMENT BEGIN"))
      << "libgomp started more than once: " << out;
  // An explicit policy wins.
  shell("OMP_WAIT_POLICY=active SPA_FRONT_EXEC=1 OMP_DISPLAY_ENV=verbose " + kFront + " model-info /nonexistent.npz 2>&1", &out);
  EXPECT_EQ(out.find("GOMP_SPINCOUNT = '0'"), std::string::npos) << out;
}

TEST(CliFront, ProgramsLinkOnlyWhatTheyNeed) {
  std::string out;
  ASSERT_EQ(shell("readelf -d " + kFront + " | grep NEEDED", &out), 0);
  EXPECT_EQ(out.find("torch"), std::string::npos) << "the front must not load LibTorch: " << out;
  ASSERT_EQ(shell("readelf -d " + kBuild + "/spa-cli | grep NEEDED", &out), 0);
  EXPECT_NE(out.find("torch"), std::string::npos) << out;
  EXPECT_EQ(out.find("Open3D"), std::string::npos) << "Open3D belongs in libspa_open3d.so only: " << out;
}

TEST(CliFront, Open3dMesherWithoutThePluginIsAClearError) {
  // This test process never loaded the plugin, so the loader looks where the variable says.
  setenv("SPA_OPEN3D_PLUGIN", "/nonexistent/libspa_open3d.so", 1);
  spa::MatX3f points(64, 3), normals(64, 3);
  for (int i = 0; i < 64; ++i) {
    const float a = 0.1f * i, b = 0.37f * i;
    normals.row(i) << std::cos(a) * std::sin(b), std::sin(a) * std::sin(b), std::cos(b);
    points.row(i) = 0.2f * normals.row(i);
  }
  spa::mesh::MesherOptions o;
  o.name = "open3d";
  try {
    spa::mesh::reconstruct_surface(points, normals, o);
    ADD_FAILURE() << "expected an error";
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("Open3D plugin"), std::string::npos) << msg;
    EXPECT_NE(msg.find("/nonexistent/libspa_open3d.so"), std::string::npos) << msg;
    EXPECT_NE(msg.find("spectral"), std::string::npos) << msg;
  }
  unsetenv("SPA_OPEN3D_PLUGIN");
}

// Issue #22's 201-byte pickle, through the verb a user runs: rejected by the parser before any
// body model is read (the model path does not even exist), with an error naming the file.
TEST(CliFront, PoseRejectsABadParamsFileBeforeLoadingTheModel) {
  const std::string bad = std::string(SPA_SOURCE_DIR) + "/fuzz/regressions/pickle/issue22-frame-dup-build.pkl";
  std::string out;
  EXPECT_EQ(shell(kFront + " pose --model /nonexistent/model.npz --params " + bad + " --out /tmp/spa_never.ply 2>&1", &out), 1);
  EXPECT_NE(out.find("issue22-frame-dup-build.pkl"), std::string::npos) << out;
  EXPECT_NE(out.find("FRAME"), std::string::npos) << out;
  EXPECT_EQ(out.find("model.npz"), std::string::npos) << "the model should not have been opened: " << out;
}

#include "../../apps/cli/demo_report.h"

// The demo report's Markdown subset: headings, paragraphs joined, images, pipe tables with a
// header row and no separator row, `code` and **bold**, HTML special characters escaped.
TEST(DemoReport, MarkdownSubsetBecomesHtml) {
  const std::string html = spa::cli::markdown_to_html(
      "# Title <1>\n\nOne `spa demo` line\nand **two** & more.\n\n![parts](renders/a b.png)\n\n"
      "| method | CD |\n|---|---|\n| avatar | 1.23 |\n\nAfter.\n");
  EXPECT_EQ(html,
            "<h1>Title &lt;1&gt;</h1>\n"
            "<p>One <code>spa demo</code> line and <b>two</b> &amp; more.</p>\n"
            "<p><img alt=\"parts\" src=\"renders/a b.png\"></p>\n"
            "<table>\n<tr><th>method</th><th>CD</th></tr>\n<tr><td>avatar</td><td>1.23</td></tr>\n</table>\n"
            "<p>After.</p>\n");
}

// Without a built viewer the report still has both pages, and says how to get the viewer.
TEST(DemoReport, WithoutAViewerSaysHowToBuildIt) {
  spa::test::TempDir dir;
  std::filesystem::create_directories(dir / "animation/alice");
  spa::write_text_atomic(dir / "animation/alice/avatar.glb", "not read");
  const spa::test::AllowWarnings warns;  // "the web viewer is not built"
  EXPECT_EQ(spa::cli::write_demo_report(dir.path(), "spa demo", dir / "no_viewer"), 0);
  const std::string html = spa::read_file_text(dir / "report.html");
  EXPECT_NE(html.find("scripts/setup.sh --web"), std::string::npos) << html;
  EXPECT_EQ(html.find("<iframe"), std::string::npos) << html;
  EXPECT_NE(spa::read_file_text(dir / "report.md").find("(no metrics)"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "viewer"));
}
