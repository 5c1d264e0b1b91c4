// Replays every file of fuzz/corpus/<target>/ and fuzz/regressions/<target>/ through what the
// fuzzer of that target does (fuzz/fuzz_targets.h), each in a forked child under a memory limit
// (RLIMIT_AS: the child's address space at the fork plus kMemoryLimit) and a time limit
// (alarm), so a parser regression in memory or time fails CI without a fuzzing run. The
// limits are far below what the regressions took before their fixes (issue #22's 201-byte
// pickle: 7 GB and 34 s) and far above the readers' budgets for these small files
// (spa/io/read_budget.h).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <new>
#include <string>
#include <vector>

#include "fuzz_targets.h"
#include "spa/core/fs.h"

namespace spa::io {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kMemoryLimit = int64_t(256) << 20;  // bytes of address space above the fork's
constexpr unsigned kTimeLimitSeconds = 5;             // per file (they take milliseconds)

const fs::path kFuzzDir = fs::path(SPA_TEST_DIR) / ".." / "fuzz";

struct ChildResult {
  bool ok = false;      // exited normally with status 0
  std::string why;      // otherwise: what went wrong
  std::string message;  // what the child wrote to its pipe (an error message, for example)
  double seconds = 0;
  int64_t peak_rss_growth = 0;  // bytes: the child's peak RSS minus the parent's RSS at the fork
};

int64_t address_space_bytes() {
  long pages = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
    std::fclose(f);
  }
  return static_cast<int64_t>(pages) * sysconf(_SC_PAGESIZE);
}

int64_t resident_bytes() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<int64_t>(resident) * sysconf(_SC_PAGESIZE);
}

// Runs `work` in a child process under the limits; what it returns is passed back as `message`.
ChildResult run_limited(const std::function<std::string()>& work) {
  ChildResult r;
  int fds[2];
  if (pipe(fds) != 0) {
    r.why = "pipe() failed";
    return r;
  }
  std::fflush(nullptr);
  const int64_t rss_at_fork = resident_bytes();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    r.why = "fork() failed";
    return r;
  }
  if (pid == 0) {
    close(fds[0]);
    const rlim_t limit = static_cast<rlim_t>(address_space_bytes() + kMemoryLimit);
    const rlimit as{limit, limit};
    setrlimit(RLIMIT_AS, &as);
    alarm(kTimeLimitSeconds);  // SIGALRM's default action ends the child
    int code = 0;
    std::string msg;
    try {
      msg = work();
    } catch (const std::bad_alloc&) {
      msg = "std::bad_alloc (over the memory limit)";
      code = 3;
    } catch (const std::exception& e) {
      msg = std::string("exception other than spa::Error: ") + e.what();
      code = 4;
    }
    const ssize_t w = write(fds[1], msg.data(), msg.size());
    (void)w;
    _exit(code);
  }
  close(fds[1]);
  char buf[4096];
  for (ssize_t k; (k = read(fds[0], buf, sizeof buf)) > 0;) r.message.append(buf, static_cast<size_t>(k));
  close(fds[0]);
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.peak_rss_growth = static_cast<int64_t>(ru.ru_maxrss) * 1024 - rss_at_fork;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    r.ok = true;
  } else if (WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM) {
    r.why = fmt::format("over the time limit of {} s", kTimeLimitSeconds);
  } else if (WIFSIGNALED(status)) {
    r.why = fmt::format("killed by signal {}", WTERMSIG(status));
  } else {
    r.why = fmt::format("exit status {}: {}", WEXITSTATUS(status), r.message);
  }
  return r;
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(FuzzReplay, EveryCorpusAndRegressionFileStaysWithinMemoryAndTime) {
  int replayed = 0, regressions = 0;
  for (const char* set : {"regressions", "corpus"}) {
    const fs::path root = kFuzzDir / set;
    if (!fs::is_directory(root)) continue;
    for (const auto& target_dir : fs::directory_iterator(root)) {
      if (!target_dir.is_directory()) continue;
      const std::string target = target_dir.path().filename().string();
      const fuzz::OneInput fn = fuzz::target_named(target);
      ASSERT_NE(fn, nullptr) << "no reader for fuzz folder " << target_dir.path();
      for (const fs::path& file : files_in(target_dir.path())) {
        const std::vector<uint8_t> bytes = read_file_bytes(file);
        const ChildResult r = run_limited([&] {
          fn(bytes.data(), bytes.size());
          return std::string();
        });
        EXPECT_TRUE(r.ok) << file << ": " << r.why;
        EXPECT_LT(r.seconds, kTimeLimitSeconds) << file;
        EXPECT_LT(r.peak_rss_growth, kMemoryLimit) << file;
        ++replayed;
        regressions += std::string(set) == "regressions";
      }
    }
  }
  EXPECT_GE(regressions, 2) << "fuzz/regressions/ is missing";
  EXPECT_GE(replayed, 30) << "fuzz/corpus/ is missing";
}

// Issue #22: the 201-byte pickle that took 7 GB and 34 s is rejected at once, by its FRAME
// length; the same bytes without the FRAME are rejected by the pickle budget (DUP + BUILD on
// one dict doubles it), both with an error naming the file.
TEST(FuzzReplay, Issue22PickleIsRejectedFastWithAClearError) {
  const struct {
    const char* file;
    const char* expect;
  } cases[] = {{"issue22-frame-dup-build.pkl", "FRAME of"},
               {"issue22-dup-build-noframe.pkl", "past its memory budget"}};
  for (const auto& c : cases) {
    const fs::path path = kFuzzDir / "regressions" / "pickle" / c.file;
    ASSERT_TRUE(fs::exists(path)) << path;
    const ChildResult r = run_limited([&]() -> std::string {
      try {
        (void)read_pickle(path);
      } catch (const Error& e) {
        return e.what();
      }
      return "(no error)";
    });
    ASSERT_TRUE(r.ok) << c.file << ": " << r.why;
    EXPECT_LT(r.seconds, 1.0) << c.file;
    EXPECT_NE(r.message.find(c.expect), std::string::npos) << c.file << ": " << r.message;
    EXPECT_NE(r.message.find(c.file), std::string::npos) << "the error should name the file: " << r.message;
  }
}

// fuzz_image found it: a JPEG Huffman table declaring more than 256 codes made Debian's
// stb_image 2.27 write past its tables (UBSan: index 257 out of bounds); it is rejected before
// stb sees it, and ordinary JPEGs still decode.
TEST(FuzzReplay, JpegWithAnOversizedHuffmanTableIsRejected) {
  const auto bad = read_file_bytes(kFuzzDir / "regressions" / "image" / "jpeg-dht-over-256-codes.jpg");
  try {
    decode_image(bad.data(), bad.size(), "dht.jpg");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dht.jpg: corrupt JPEG: a Huffman table (DHT) declares"), std::string::npos)
        << e.what();
  }
  const auto good = read_file_bytes(kFuzzDir / "corpus" / "image" / "rgb8.jpg");
  const Image im = decode_image(good.data(), good.size(), "rgb8.jpg");
  EXPECT_EQ(im.width, 8);
  EXPECT_EQ(im.height, 8);
  EXPECT_EQ(im.channels, 3);
}

}  // namespace
}  // namespace spa::io
