#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <thread>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/mesh.h"
#include "spa/core/progress.h"
#include "spa/core/runtime.h"
#include "test_util.h"

using namespace spa;

TEST(Error, CheckThrowsWithMessageAndLocation) {
  try {
    SPA_CHECK(1 + 1 == 3, "key '{}' has shape {}, expected {}", "betas", 7, 10);
    FAIL() << "no throw";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("key 'betas' has shape 7, expected 10"), std::string::npos) << m;
    EXPECT_NE(m.find("test_core.cpp"), std::string::npos) << m;
  }
}

TEST(Fs, AtomicWriteLeavesOldFileOnFailure) {
  test::TempDir dir;
  const auto p = dir / "out.txt";
  write_text_atomic(p, "good");
  EXPECT_THROW(write_file_atomic(p,
                                 [](const fs::path& tmp) {
                                   std::ofstream(tmp) << "half";
                                   SPA_THROW("simulated failure");
                                 }),
               Error);
  EXPECT_EQ(read_file_text(p), "good");
  int files = 0;
  for (auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1) << "temporary file left behind";
}

TEST(Fs, MissingFileNamesPath) {
  try {
    read_file_bytes("/nonexistent/x.bin");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.bin"), std::string::npos);
  }
}

// Only regular files are read: a FIFO would block open(), /dev/zero never end, and a folder's size
// read as 2^63 bytes (std::bad_alloc). Each is refused at once, naming the path.
TEST(Fs, ReadsRegularFilesOnly) {
  test::TempDir dir;
  const auto fifo = dir / "pipe.npz";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directory(dir / "folder.npz");
  for (const fs::path& p : {fifo, dir / "folder.npz", fs::path("/dev/zero")}) {
    try {
      read_file_bytes(p);
      FAIL() << p;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(p.string()));
      EXPECT_THAT(e.what(), ::testing::HasSubstr("not a regular file"));
    }
  }
  write_text_atomic(dir / "a.txt", "abc");
  EXPECT_EQ(read_file_text(dir / "a.txt"), "abc");
}

// Nesting past 512 levels is refused while parsing (merge_patch recursed once a level and a
// 100000-deep config overflowed the stack); 512 levels still read.
TEST(Json, DeepNestingIsRefused) {
  test::TempDir dir;
  std::string deep;
  for (int i = 0; i < 100000; ++i) deep += "{\"a\":";
  deep += "1" + std::string(100000, '}');
  write_text_atomic(dir / "deep.json", deep);
  EXPECT_THAT([&] { read_json_file(dir / "deep.json"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("nests deeper than 512 levels")));
  write_text_atomic(dir / "ok.json", std::string(511, '[') + std::string(511, ']'));
  EXPECT_TRUE(read_json_file(dir / "ok.json").is_array());
}

// The rule of every verb with a folder output (fs.h require_new_or_empty_output_dir).
TEST(Fs, OutputFolderMustBeNewOrEmpty) {
  test::TempDir dir;
  const auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  const std::vector<std::string> own = {"composition.json"};
  EXPECT_FALSE(require_new_or_empty_output_dir(dir / "new", false, "spa x", own));
  EXPECT_FALSE(fs::exists(dir / "new")) << "the check creates nothing";
  fs::create_directories(dir / "empty");
  EXPECT_FALSE(require_new_or_empty_output_dir(dir / "empty", false, "spa x", own));
  write_text_atomic(dir / "file", "x");
  EXPECT_THAT(message([&] { require_new_or_empty_output_dir(dir / "file", true, "spa x", own); }),
              ::testing::HasSubstr("is not a folder"));

  // A user's folder: refused with and without --force, one line naming it and --force.
  const fs::path user = dir / "user";
  write_text_atomic(user / "notes.txt", "mine");
  for (bool force : {false, true}) {
    const auto m = message([&] { require_new_or_empty_output_dir(user, force, "spa x", own); });
    EXPECT_THAT(m, ::testing::HasSubstr("spa x"));
    EXPECT_THAT(m, ::testing::HasSubstr("'" + user.string() + "'"));
    EXPECT_THAT(m, ::testing::HasSubstr("--force"));
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  EXPECT_THROW(remove_output_dir(user, "spa x", own), Error);
  EXPECT_EQ(read_file_text(user / "notes.txt"), "mine");
  // Without markers --force writes into it, and nothing is to be removed.
  EXPECT_THROW(require_new_or_empty_output_dir(user, false, "spa x"), Error);
  EXPECT_FALSE(require_new_or_empty_output_dir(user, true, "spa x"));
  EXPECT_THROW(remove_output_dir(user, "spa x", {}), Error);

  // The verb's own earlier output: refused without --force, replaced with it.
  const fs::path earlier = dir / "earlier";
  write_text_atomic(earlier / "composition.json", "{}");
  EXPECT_THROW(require_new_or_empty_output_dir(earlier, false, "spa x", own), Error);
  EXPECT_TRUE(require_new_or_empty_output_dir(earlier, true, "spa x", own));
  EXPECT_TRUE(fs::exists(earlier / "composition.json")) << "the check removes nothing";
  // Never the current folder or one above it.
  const fs::path cwd = fs::current_path();
  fs::current_path(earlier);
  EXPECT_THAT(message([&] { remove_output_dir(".", "spa x", own); }), ::testing::HasSubstr("current folder"));
  fs::create_directories("sub");
  EXPECT_THROW(remove_output_dir(earlier, "spa x", own), Error);
  fs::current_path(cwd);
  remove_output_dir(earlier.string() + "/", "spa x", own);
  EXPECT_FALSE(fs::exists(earlier));
  EXPECT_EQ(read_file_text(user / "notes.txt"), "mine");
}

TEST(Json, MergePatchOverridesAndDeletes) {
  Json base = Json::parse(R"({"a": 1, "b": {"c": 2, "d": 3}})");
  Json out = merge_patch(base, Json::parse(R"({"b": {"c": 5, "d": null}})"));
  EXPECT_EQ(out["a"], 1);
  EXPECT_EQ(out["b"]["c"], 5);
  EXPECT_FALSE(out["b"].contains("d"));
  EXPECT_EQ(json_get<int>(out, "a", 0), 1);
  EXPECT_EQ(json_get<int>(out, "zz", 7), 7);
  EXPECT_THROW(json_get<int>(Json::parse(R"({"a": "x"})"), "a", 0), Error);
}

TEST(Mesh, NormalsOfTetrahedronPointOutward) {
  MatX3f V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  MatX3i F(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const MatX3f N = per_face_normals(V, F);
  const Eigen::RowVector3f centre(0.25f, 0.25f, 0.25f);
  for (int f = 0; f < 4; ++f) {
    const Eigen::RowVector3f c = (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))) / 3.0f;
    EXPECT_GT(N.row(f).dot(c - centre), 0) << "face " << f;
  }
  EXPECT_NEAR(face_areas(V, F).sum(), 1.5 + std::sqrt(3.0) / 2, 1e-5);
  Mesh m;
  m.vertices = V;
  m.faces = F;
  EXPECT_NO_THROW(validate_mesh(m, "tet"));
  m.faces(0, 0) = 9;
  EXPECT_THROW(validate_mesh(m, "tet"), Error);
}

TEST(Progress, FormatsDurations) {
  EXPECT_EQ(format_duration(65), "01:05");
  EXPECT_EQ(format_duration(3725), "1:02:05");
}

// A resumed job (spa train --resume) starts its progress at the steps done before: those must not
// count toward this run's rate (issue 16: 68 steps/s shown for a run at 0.8 steps/s).
TEST(Progress, ResumedStepsStayOutOfTheRate) {
  Progress p("test", 2000, 1e9);
  p.start_at(1000);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  p.tick(1);
  // One step in at least 20 ms: at most 50 steps/s, whatever the clock; counting the 1,000
  // earlier steps would give over 50,000.
  EXPECT_GT(p.rate(), 0.0);
  EXPECT_LE(p.rate(), 1.0 / 0.020);
}

// spa's own at::parallel_for loops (KNN, EMD, meshing, metrics) run on several threads only when
// spa_core is compiled with OpenMP; without it they silently ran on one (measured: an EMD batch
// of 2 took 1.9x one item).
TEST(Runtime, ParallelForUsesTheConfiguredThreads) {
  const int before = spa::runtime_threads();
  spa::configure_runtime({2});
  EXPECT_EQ(spa::parallel_for_threads(), 2);
  spa::configure_runtime({1});
  EXPECT_EQ(spa::parallel_for_threads(), 1);
  spa::configure_runtime({before});
}
