// The process group on loopback, two ranks as two threads of this process, over either store (a
// TCPStore on a free port, a FileStore in a private folder): sums, broadcasts and the
// shard-weighted gradient all-reduce give the expected values on both; a port in use, an
// unreachable master, a rank that never joins, a duplicated RANK, mismatched WORLD_SIZEs and a
// rank that stops answering are each one clear error, the last within the timeout and naming the
// rank. A TCPStore warns once that its port is open; a file store in a shared folder is refused.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "dist_test_util.h"
#include "spa/core/error.h"
#include "spa/dist/gradient_sync.h"
#include "spa/dist/process_group.h"
#include "test_util.h"

namespace spa::dist {
namespace {

using std::chrono::milliseconds;

DistEnv env_for(int rank, int world, int port) {
  DistEnv e;
  e.rank = rank;
  e.world_size = world;
  e.master_addr = "127.0.0.1";
  e.master_port = port;
  e.source = "test";
  return e;
}

// Where a test's ranks meet: a free loopback port (TCPStore) or a new file in a folder of mode
// 0700 (FileStore, as `spa launch` makes it).
struct Rendezvous {
  explicit Rendezvous(bool file) : file(file) {
    std::filesystem::permissions(dir.path(), std::filesystem::perms::owner_all);
  }
  DistEnv env(int rank, int world) const {
    auto e = env_for(rank, world, port);
    if (file) e.rendezvous_file = (dir / "rendezvous").string();
    return e;
  }
  bool file;
  int port = test::free_port();
  test::TempDir dir{"dist_rendezvous"};
};

// Each test below runs on both stores. A TCPStore's rank 0 warns about its open port (tested
// once below); a FileStore must not warn.
class ProcessGroupOn : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    if (!GetParam()) allow_.emplace();
  }
  Rendezvous rz{GetParam()};

 private:
  std::optional<test::AllowWarnings> allow_;
};
std::string store_name(const ::testing::TestParamInfo<bool>& p) { return p.param ? "FileStore" : "TcpStore"; }

// Runs body(rank) on `world` threads; an exception fails the test with its message.
void on_ranks(int world, const std::function<void(int)>& body) {
  std::vector<std::thread> ts;
  for (int r = 0; r < world; ++r)
    ts.emplace_back([&, r] {
      try {
        body(r);
      } catch (const std::exception& e) {
        ADD_FAILURE() << "rank " << r << ": " << e.what();
      }
    });
  for (auto& t : ts) t.join();
}

std::string join_error(const DistEnv& env, milliseconds timeout) {
  try {
    ProcessGroup::join(env, timeout);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST_P(ProcessGroupOn, TwoRanksSumBroadcastAndWeightGradients) {
  on_ranks(2, [&](int r) {
    auto g = ProcessGroup::join(rz.env(r, 2), std::chrono::seconds(30));
    EXPECT_EQ(g->size(), 2);
    auto t = torch::full({3}, static_cast<float>(r + 1));
    g->allreduce_sum(t, "sum");
    EXPECT_TRUE(torch::equal(t, torch::full({3}, 3.0f))) << t;

    auto a = torch::full({2}, r == 0 ? 7.0f : -1.0f), b = torch::full({1, 3}, r == 0 ? 5.0f : 0.0f);
    broadcast_tensors(*g, {a, b}, "broadcast");
    EXPECT_TRUE(torch::equal(a, torch::full({2}, 7.0f)) && torch::equal(b, torch::full({1, 3}, 5.0f)));

    std::string bytes = r == 0 ? std::string("checkpoint\0bytes", 16) : "";
    g->broadcast_bytes(bytes, 0, "bytes");
    EXPECT_EQ(bytes, std::string("checkpoint\0bytes", 16));

    // A global batch of 3 items split 2 + 1: rank 0's mean over 2, rank 1's over 1, weighted
    // 2/3 and 1/3, is the mean over all 3. Item i has loss x_i * p with x = 1, 2, 6: the global
    // gradient is (1 + 2 + 6) / 3 = 3 and the logged term the same.
    const auto sh = shard_of(3, r, 2);
    EXPECT_EQ(sh.size(), r == 0 ? 2 : 1);
    const auto x = torch::tensor({1.0f, 2.0f, 6.0f}).slice(0, sh.begin, sh.end);
    auto p = torch::ones({1}, torch::requires_grad());
    auto loss = (x * p).mean();
    loss.backward();
    std::map<std::string, double> terms{{"total", loss.item<double>()}};
    allreduce_gradients(*g, {p}, static_cast<double>(sh.size()) / 3.0, &terms, "gradients");
    EXPECT_NEAR(p.grad().item<float>(), 3.0f, 1e-6);
    EXPECT_NEAR(terms["total"], 3.0, 1e-6);
  });
}

TEST(ProcessGroup, ShardsCoverTheBatchOnce) {
  for (int world = 1; world <= 5; ++world)
    for (int64_t n = world; n <= 11; ++n) {
      int64_t next = 0;
      for (int r = 0; r < world; ++r) {
        const auto s = shard_of(n, r, world);
        EXPECT_EQ(s.begin, next);
        EXPECT_GE(s.size(), n / world);
        EXPECT_LE(s.size(), n / world + 1);
        next = s.end;
      }
      EXPECT_EQ(next, n);
    }
}

TEST(ProcessGroup, PortInUseIsOneClearLine) {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  ASSERT_EQ(bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(listen(s, 1), 0);
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  const std::string e = join_error(env_for(0, 2, port), std::chrono::seconds(5));
  close(s);
  EXPECT_NE(e.find(fmt::format("MASTER_PORT {} is in use on this machine", port)), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST(ProcessGroup, UnreachableMasterIsOneClearLine) {
  const int port = test::free_port();  // nobody listens there
  const std::string e = join_error(env_for(1, 2, port), milliseconds(1500));
  EXPECT_NE(e.find(fmt::format("rank 1 cannot reach the master at 127.0.0.1:{} within 1.5 s", port)),
            std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST_P(ProcessGroupOn, ARankThatNeverJoinsIsNamed) {
  const std::string e = join_error(rz.env(0, 3), milliseconds(1500));
  EXPECT_NE(e.find("ranks 1, 2 did not join the group"), std::string::npos) << e;
  EXPECT_NE(e.find(rz.file ? "the same SPA_RENDEZVOUS_FILE and WORLD_SIZE" : "the same MASTER_ADDR, MASTER_PORT"),
            std::string::npos) << e;
}

TEST_P(ProcessGroupOn, ADuplicatedRankIsNamed) {
  // Ranks 0, 1 and a second 1: the second rank 1 to announce itself stops; the others form the group.
  std::atomic<int> errors{0};
  std::mutex m;
  std::string message;
  std::vector<std::thread> ts;
  std::atomic<int> finished{0};
  for (int r : {0, 1, 1})
    ts.emplace_back([&, r] {
      std::shared_ptr<ProcessGroup> g;
      std::string e;
      try {
        g = ProcessGroup::join(rz.env(r, 2), std::chrono::seconds(10));
      } catch (const std::exception& ex) {
        e = ex.what();
      }
      ++finished;
      // The group (rank 0 serves the store) stays until every thread has joined or failed: a late
      // duplicate must meet the store, not a master that has already left.
      while (finished.load() < 3) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (!e.empty()) {
        std::lock_guard<std::mutex> lock(m);
        message = e;
        ++errors;
      }
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(errors.load(), 1) << message;
  EXPECT_NE(message.find("RANK 1 is used by two processes in the group"), std::string::npos) << message;
}

TEST_P(ProcessGroupOn, MismatchedWorldSizesAreNamed) {
  std::atomic<int> errors{0};
  std::string message;
  std::vector<std::thread> ts;
  for (int r = 0; r < 2; ++r)
    ts.emplace_back([&, r] {
      // Rank 1 believes in 3 ranks; rank 0 waits for 2.
      auto env = rz.env(r, r == 0 ? 2 : 3);
      const std::string e = join_error(env, std::chrono::seconds(3));
      if (!e.empty() && r == 0) message = e;
      if (!e.empty()) ++errors;
    });
  for (auto& t : ts) t.join();
  EXPECT_GE(errors.load(), 1);
  EXPECT_NE(message.find("rank 1 was started with WORLD_SIZE=3, rank 0 with 2"), std::string::npos) << message;
}

TEST_P(ProcessGroupOn, AHungRankIsNamedWithinTheTimeout) {
  std::atomic<bool> done{false};
  std::string error;
  on_ranks(2, [&](int r) {
    // 5 s, not 1: the same timeout bounds the join, and on a loaded machine (ctest -j2 beside the
    // fuzz build) rank 1 has missed a 1 s connect to rank 0's TCPStore.
    auto g = ProcessGroup::join(rz.env(r, 2), milliseconds(5000));
    if (r == 1) {
      // Joined, then never takes part (as a rank stuck in a long computation or stopped).
      while (!done) std::this_thread::sleep_for(milliseconds(20));
      return;
    }
    auto t = torch::ones({4});
    try {
      g->allreduce_sum(t, "geometry step 7");
    } catch (const spa::Error& e) {
      error = e.what();
    }
    done = true;
  });
  EXPECT_NE(error.find("geometry step 7: rank 1 did not take part within the 5 s timeout"), std::string::npos)
      << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

INSTANTIATE_TEST_SUITE_P(Stores, ProcessGroupOn, ::testing::Values(false, true), store_name);

// Collects the warnings logged while it is installed.
class WarningLog : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::vector<std::string> lines;

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    if (msg.level >= spdlog::level::warn) lines.emplace_back(msg.payload.begin(), msg.payload.end());
  }
  void flush_() override {}
};

TEST(ProcessGroup, ATcpStoreWarnsOnceThatItsPortIsOpen) {
  // In a fresh process (the warning is once per process, and an earlier test may have given it):
  // two groups, one after the other; the child's exit code is the number of warnings.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  test::AllowWarnings allow;
  EXPECT_EXIT(
      {
        auto sink = std::make_shared<WarningLog>();
        spdlog::default_logger()->sinks().push_back(sink);
        for (int run = 0; run < 2; ++run) {
          const int port = test::free_port();
          on_ranks(2, [&](int r) { ProcessGroup::join(env_for(r, 2, port), std::chrono::seconds(30)); });
        }
        std::fflush(stderr);
        std::_Exit(static_cast<int>(sink->lines.size()));
      },
      ::testing::ExitedWithCode(1), "rendezvous port [0-9]+ .*accepts unauthenticated connections from any host");
}

TEST(ProcessGroup, AFileStoreInASharedFolderIsRefused) {
  test::TempDir dir("dist_shared");
  std::filesystem::permissions(dir.path(), std::filesystem::perms::all);  // 0777, as a careless /tmp/x
  auto env = env_for(0, 2, 0);
  env.rendezvous_file = (dir / "rendezvous").string();
  const std::string e = join_error(env, milliseconds(1000));
  EXPECT_NE(e.find("is writable by other users (mode 777)"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "rendezvous")) << "refused before the file is made";
  env.rendezvous_file = (dir / "missing" / "rendezvous").string();
  EXPECT_NE(join_error(env, milliseconds(1000)).find("does not exist"), std::string::npos);
}

}  // namespace
}  // namespace spa::dist
