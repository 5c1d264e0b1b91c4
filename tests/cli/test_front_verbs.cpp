// The `spa` front runs `model-info` and a one-frame `pose` itself, on the LibTorch-free Eigen model
// (apps/front_verbs.h); SPA_FRONT_EXEC=1 makes it hand them to spa-cli as before. Both programs
// must print the same text, write the same meshes (1e-5 m) and fail with the same messages.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "spa/core/fs.h"
#include "spa/io/npz.h"
#include "spa/io/ply.h"
#include "test_util.h"

namespace {

const std::string kFront = std::string(SPA_BUILD_DIR) + "/spa";
const std::string kViaCli = "SPA_FRONT_EXEC=1 " + kFront;

struct Result {
  int rc = -1;
  std::string out, err;  // err without the log lines' "[HH:MM:SS] " stamps
};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Result run(const std::string& cmd, const spa::test::TempDir& dir) {
  const auto out = dir / "stdout.txt", err = dir / "stderr.txt";
  const int status = std::system((cmd + " >" + out.string() + " 2>" + err.string()).c_str());
  Result r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = std::regex_replace(slurp(err), std::regex(R"(\[\d\d:\d\d:\d\d\] )"), "");
  return r;
}

// The two models of the issue: `make-body-model --layout v1.0 --vertices 13500` and the default.
class FrontVerbs : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new spa::test::TempDir("spa_front_verbs");
    const std::string v10 = (*dir_ / "v10.npz").string(), v11 = (*dir_ / "v11.npz").string();
    ASSERT_EQ(run(kFront + " make-body-model --layout v1.0 --vertices 13500 --quiet --out " + v10, *dir_).rc, 0);
    ASSERT_EQ(run(kFront + " make-body-model --quiet --out " + v11, *dir_).rc, 0);
    models_ = {v10, v11};
  }
  static void TearDownTestSuite() { delete dir_; }
  static spa::test::TempDir* dir_;
  static std::vector<std::string> models_;
};
spa::test::TempDir* FrontVerbs::dir_ = nullptr;
std::vector<std::string> FrontVerbs::models_;

TEST_F(FrontVerbs, ModelInfoIsSpaClisText) {
  for (const auto& m : models_) {
    const Result front = run("SPA_CLI=/nonexistent " + kFront + " model-info " + m, *dir_);  // no spa-cli needed
    const Result cli = run(kViaCli + " model-info " + m, *dir_);
    EXPECT_EQ(front.rc, 0) << front.err;
    EXPECT_EQ(cli.rc, 0) << cli.err;
    EXPECT_NE(front.out.find("layout:"), std::string::npos) << front.out;
    EXPECT_EQ(front.out, cli.out);
  }
}

// Random parameters for every key, as a JSON file.
std::string random_params(const spa::test::TempDir& dir, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 0.4);
  const std::pair<const char*, int> keys[] = {{"betas", 10},   {"expression", 10},     {"global_orient", 3},
                                              {"body_pose", 63}, {"jaw_pose", 3},     {"leye_pose", 3},
                                              {"reye_pose", 3},  {"left_hand_pose", 45}, {"right_hand_pose", 45},
                                              {"transl", 3}};
  std::string json = "{";
  for (const auto& [k, w] : keys) {
    json += std::string(json.size() > 1 ? ", " : "") + "\"" + k + "\": [[";
    for (int i = 0; i < w; ++i) json += (i ? ", " : "") + std::to_string(n(rng));
    json += "]]";
  }
  const auto path = dir / ("params" + std::to_string(seed) + ".json");
  spa::write_text_atomic(path, json + "}");
  return path.string();
}

void expect_same_ply(const std::filesystem::path& a, const std::filesystem::path& b) {
  const auto ma = spa::io::read_ply(a), mb = spa::io::read_ply(b);
  ASSERT_EQ(ma.num_vertices(), mb.num_vertices());
  EXPECT_TRUE(spa::test::all_close(ma.vertices.cast<double>(), mb.vertices.cast<double>(), 0, 1e-5)) << a;
  EXPECT_TRUE(ma.faces == mb.faces) << a;
  EXPECT_TRUE(ma.labels == mb.labels) << a;
  EXPECT_TRUE(ma.colors == mb.colors) << a;
  // Normals follow the vertices; on the small faces of hands and eyes a 1e-7 m move turns them by
  // up to about 1e-3 (measured against main's spa-cli: 1.1e-3).
  if (ma.num_faces() > 0)
    EXPECT_TRUE(spa::test::all_close(ma.normals.cast<double>(), mb.normals.cast<double>(), 0, 1e-2)) << a;
}

TEST_F(FrontVerbs, OneFramePoseIsSpaClisMesh) {
  const std::string flags[] = {"--color-parts", "--flat-hand-mean --no-correctives"};
  for (size_t i = 0; i < models_.size(); ++i)
    for (const auto& f : flags) {
      const std::string params = random_params(*dir_, static_cast<unsigned>(i + 1));
      std::string args[2];
      for (int p = 0; p < 2; ++p) {
        const std::string tag = std::to_string(p);
        args[p] = " pose --model " + models_[i] + " --params " + params + " --out " + (*dir_ / ("m" + tag + ".ply")).string() +
                  " --joints " + (*dir_ / ("j" + tag + ".ply")).string() + " " + f;
      }
      const Result front = run("SPA_CLI=/nonexistent " + kFront + args[0], *dir_), cli = run(kViaCli + args[1], *dir_);
      ASSERT_EQ(front.rc, 0) << front.err;
      ASSERT_EQ(cli.rc, 0) << cli.err;
      expect_same_ply(*dir_ / "m0.ply", *dir_ / "m1.ply");
      expect_same_ply(*dir_ / "j0.ply", *dir_ / "j1.ply");
      EXPECT_NE(front.err.find("wrote "), std::string::npos) << front.err;
    }
}

TEST_F(FrontVerbs, BadInputsFailWithSpaClisMessages) {
  // A model without J_regressor, one with a wrong shapedirs shape, params of a wrong width.
  auto arrays = spa::io::read_npz(models_[0]);
  arrays.erase("J_regressor");
  const std::string no_jr = (*dir_ / "no_jr.npz").string();
  spa::io::write_npz(no_jr, arrays);
  arrays = spa::io::read_npz(models_[1]);
  const std::string V = std::to_string(arrays["v_template"].shape[0]);
  arrays["shapedirs"].shape = {1, arrays["v_template"].shape[0] * 3, 400};
  const std::string bad_sd = (*dir_ / "bad_sd.npz").string();
  spa::io::write_npz(bad_sd, arrays);
  const std::string bad_params = (*dir_ / "bad.json").string();
  spa::write_text_atomic(bad_params, "{\"body_pose\": [[0, 0, 0]], \"transl\": [0, 0, 0]}");
  const std::string out = " --out " + (*dir_ / "never.ply").string();
  const std::string good_params = random_params(*dir_, 9);
  struct Case {
    std::string args;
    std::vector<std::string> needles;  // file, key, expected, actual
  } cases[] = {
      {"model-info " + no_jr, {no_jr, "missing key 'J_regressor'", "v_template"}},
      {"model-info " + bad_sd, {bad_sd, "'shapedirs'", "(V=" + V + ", 3, 400)", "(1, "}},
      {"model-info " + (*dir_ / "none.npz").string(), {"none.npz", "does not exist"}},
      {"pose --model " + no_jr + " --params " + good_params + out, {no_jr, "'J_regressor'"}},
      {"pose --model " + models_[1] + " --params " + bad_params + out, {bad_params, "'body_pose'", "63", "(1, 3)"}},
      {"pose --model " + models_[1] + " --params " + (*dir_ / "none.json").string() + out, {"none.json"}},
  };
  for (const auto& c : cases) {
    const Result front = run(kFront + " " + c.args, *dir_), cli = run(kViaCli + " " + c.args, *dir_);
    EXPECT_EQ(front.rc, 1) << c.args;
    EXPECT_EQ(cli.rc, 1) << c.args;
    EXPECT_EQ(front.err, cli.err) << c.args;
    for (const auto& n : c.needles) EXPECT_NE(front.err.find(n), std::string::npos) << n << " not in: " << front.err;
  }
}

}  // namespace
