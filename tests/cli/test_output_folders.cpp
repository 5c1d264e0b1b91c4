// No verb deletes a folder it was not asked to: every verb whose --out is a folder refuses an
// existing non-empty one (a user's data) with one line naming it and --force, and leaves it byte
// for byte; --force replaces only the verb's own earlier output (core/fs.h
// require_new_or_empty_output_dir). One tiny model, subject and avatar for the whole suite.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spa/cli/cli.h"
#include "spa/core/fs.h"
#include "test_util.h"

using spa::cli::run_cli;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

class OutputFolders : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new spa::test::TempDir("spa_output_folders");
    const std::string d = dir_->path().string();
    model_ = d + "/model.npz", subject_ = d + "/subject", avatar_ = d + "/avatar";
    ASSERT_EQ(run_cli({"make-body-model", "--out", model_, "--vertices", "3000", "--quiet"}), 0);
    ASSERT_EQ(run_cli({"make-subject", "--model", model_, "--out", subject_, "--train-takes", "1", "--test-takes", "1",
                       "--frames", "2", "--test-frames", "1", "--faces", "6000", "--atlas", "256", "--formats", "ply",
                       "--quiet"}),
              0);
    // An avatar only to be refused, replaced and composed: a few steps of each stage.
    spa::write_text_atomic(d + "/steps.json", R"({"stage0_steps": 2, "geometry_steps": 2, "semantic_steps": 2,
                                                  "ae_steps": 2, "appearance_steps": 2, "checkpoint_every": 100})");
    ASSERT_EQ(run_cli({"train", "--model", model_, "--subject", subject_, "--out", avatar_, "--preset", "tiny",
                       "--config", d + "/steps.json", "--quiet"}),
              0);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  // A folder of a user's: a file at the top and one in a subfolder.
  static fs::path user_folder(const std::string& name) {
    const fs::path p = dir_->path() / name;
    fs::create_directories(p / "keep");
    spa::write_text_atomic(p / "notes.txt", std::string("a user's notes\n\x01\x02", 17));
    spa::write_text_atomic(p / "keep" / "scan.ply", "not spa's\n");
    return p;
  }
  static void expect_intact(const fs::path& p) {
    ASSERT_TRUE(fs::is_regular_file(p / "notes.txt")) << p << " lost the user's file";
    EXPECT_EQ(spa::read_file_text(p / "notes.txt"), std::string("a user's notes\n\x01\x02", 17));
    ASSERT_TRUE(fs::is_regular_file(p / "keep" / "scan.ply")) << p << " lost the user's subfolder";
    EXPECT_EQ(spa::read_file_text(p / "keep" / "scan.ply"), "not spa's\n");
    int entries = 0;
    for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(p)) ++entries;
    EXPECT_EQ(entries, 3) << p << ": the verb wrote into the user's folder";
  }
  // The verb fails (exit 1) with a one-line error naming the folder and --force; the folder is intact.
  static void expect_refused(const std::vector<std::string>& args, const fs::path& folder) {
    ::testing::internal::CaptureStderr();
    const int rc = run_cli(args);
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(rc, 1) << args[0] << " did not refuse " << folder << "; stderr: " << err;
    expect_intact(folder);
    EXPECT_THAT(err, HasSubstr("'" + folder.string() + "'"));
    EXPECT_THAT(err, HasSubstr("--force"));
    const auto at = err.find("spa " + args[0] + ": error: ");
    ASSERT_NE(at, std::string::npos) << err;
    EXPECT_EQ(err.find('\n', at), err.size() - 1) << "not one line: " << err.substr(at);
  }
  static spa::test::TempDir* dir_;
  static std::string model_, subject_, avatar_;
};
spa::test::TempDir* OutputFolders::dir_ = nullptr;
std::string OutputFolders::model_, OutputFolders::subject_, OutputFolders::avatar_;

}  // namespace

TEST_F(OutputFolders, ComposeKeepsAUsersFolderAndReplacesOnlyItsOwnOutput) {
  const auto user = user_folder("compose_user");
  const std::vector<std::string> compose = {"compose", "--base", avatar_, "--donor", avatar_, "--parts", "body", "--out"};
  auto with = [&](const fs::path& out, std::vector<std::string> extra = {}) {
    auto a = compose;
    a.push_back(out.string());
    a.insert(a.end(), extra.begin(), extra.end());
    a.push_back("--quiet");
    return a;
  };
  expect_refused(with(user), user);
  expect_refused(with(user, {"--force"}), user);  // --force replaces only a composed avatar
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(run_cli(with(avatar_, {"--force"})), 1);  // nor a trained avatar
  EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("no composition.json"));
  EXPECT_TRUE(fs::exists(fs::path(avatar_) / "avatar.npz"));

  const fs::path empty = dir_->path() / "compose_empty";
  fs::create_directories(empty);
  ASSERT_EQ(run_cli(with(empty)), 0);
  ASSERT_TRUE(fs::exists(empty / "composition.json"));
  spa::write_text_atomic(empty / "composition.json.mark", "old");  // from the earlier compose's folder
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(run_cli(with(empty)), 1);  // an earlier composed avatar without --force
  EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("--force"));
  EXPECT_TRUE(fs::exists(empty / "composition.json.mark"));
  ASSERT_EQ(run_cli(with(empty, {"--force"})), 0);
  EXPECT_TRUE(fs::exists(empty / "composition.json"));
  EXPECT_FALSE(fs::exists(empty / "composition.json.mark"));
  for (const auto& e : fs::directory_iterator(dir_->path()))  // no temporary folder left beside it
    EXPECT_EQ(e.path().filename().string().find(".composing"), std::string::npos) << e.path();
}

TEST_F(OutputFolders, MakeSubjectKeepsAUsersFolder) {
  const auto user = user_folder("subject_user");
  const std::vector<std::string> a = {"make-subject", "--model", model_, "--out", user.string(), "--frames", "1",
                                      "--test-frames", "1", "--faces", "2000", "--quiet"};
  expect_refused(a, user);
  auto forced = a;
  forced.push_back("--force");
  expect_refused(forced, user);  // not an earlier spa subject (no subject.json)
}

TEST_F(OutputFolders, TrainKeepsAUsersFolderAndAFinishedAvatar) {
  const auto user = user_folder("train_user");
  const std::vector<std::string> a = {"train", "--model", model_, "--subject", subject_, "--preset", "tiny", "--quiet",
                                      "--out"};
  for (const std::vector<std::string>& extra : {std::vector<std::string>{}, {"--force"}, {"--resume"}}) {
    auto args = a;
    args.push_back(user.string());
    args.insert(args.end(), extra.begin(), extra.end());
    expect_refused(args, user);
  }
  // A finished avatar is hours of training: refused without --force, and --resume has nothing to continue.
  const auto bytes = spa::read_file_text(fs::path(avatar_) / "avatar.npz");
  for (const bool resume : {false, true}) {
    auto args = a;
    args.push_back(avatar_);
    if (resume) args.push_back("--resume");
    ::testing::internal::CaptureStderr();
    EXPECT_EQ(run_cli(args), 1);
    EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("--force"));
  }
  EXPECT_EQ(spa::read_file_text(fs::path(avatar_) / "avatar.npz"), bytes);
}

TEST_F(OutputFolders, AnimateKeepsAUsersFolder) {
  const auto user = user_folder("animate_user");
  const std::vector<std::string> a = {"animate", "--avatar", avatar_, "--motion", subject_ + "/test/Take1", "--out",
                                      user.string(), "--quiet"};
  expect_refused(a, user);
  auto forced = a;
  forced.push_back("--force");
  expect_refused(forced, user);  // not an earlier animation (no animate.json / DONE)
}

TEST_F(OutputFolders, EvalKeepsAUsersFolders) {
  const auto user = user_folder("eval_user");
  const std::vector<std::string> a = {"eval", "--avatar", avatar_, "--subject", subject_, "--quiet", "--out"};
  auto args = a;
  args.push_back(user.string());
  expect_refused(args, user);
  args.push_back("--force");
  expect_refused(args, user);  // not an earlier evaluation (no metrics.json)
  const auto meshes = user_folder("eval_user_meshes");
  args = a;
  args.insert(args.end(), {(dir_->path() / "eval_new").string(), "--meshes", meshes.string()});
  expect_refused(args, meshes);
  EXPECT_FALSE(fs::exists(dir_->path() / "eval_new"));
}

TEST_F(OutputFolders, PoseSequenceKeepsAUsersFolders) {
  const auto user = user_folder("pose_user");
  const std::string take = subject_ + "/test/Take1";
  expect_refused({"pose", "--model", model_, "--params", take, "--out", user.string(), "--quiet"}, user);
  const auto joints = user_folder("pose_user_joints");
  expect_refused({"pose", "--model", model_, "--params", take, "--out", (dir_->path() / "pose_new").string(),
                  "--joints", joints.string(), "--quiet"},
                 joints);
}

TEST_F(OutputFolders, DemoKeepsAUsersFolder) {
  const auto user = user_folder("demo_user");
  expect_refused({"demo", "--out", user.string(), "--preset", "tiny", "--quiet"}, user);
}
