// The process group on loopback, two ranks as two threads of this process: sums, broadcasts and
// the shard-weighted gradient all-reduce give the expected values on both; a port in use, an
// unreachable master, a rank that never joins and a rank that stops answering are each one
// clear error, the last within the timeout and naming the rank.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <thread>

#include "dist_test_util.h"
#include "spa/core/error.h"
#include "spa/dist/gradient_sync.h"
#include "spa/dist/process_group.h"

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

TEST(ProcessGroup, TwoRanksSumBroadcastAndWeightGradients) {
  const int port = test::free_port();
  on_ranks(2, [&](int r) {
    auto g = ProcessGroup::join(env_for(r, 2, port), std::chrono::seconds(30));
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

TEST(ProcessGroup, ARankThatNeverJoinsIsNamed) {
  const std::string e = join_error(env_for(0, 3, test::free_port()), milliseconds(1500));
  EXPECT_NE(e.find("ranks 1, 2 did not join the group"), std::string::npos) << e;
}

TEST(ProcessGroup, MismatchedWorldSizesAreNamed) {
  const int port = test::free_port();
  std::atomic<int> errors{0};
  std::string message;
  std::vector<std::thread> ts;
  for (int r = 0; r < 2; ++r)
    ts.emplace_back([&, r] {
      // Rank 1 believes in 3 ranks; rank 0 waits for 2.
      auto env = env_for(r, r == 0 ? 2 : 3, port);
      const std::string e = join_error(env, std::chrono::seconds(3));
      if (!e.empty() && r == 0) message = e;
      if (!e.empty()) ++errors;
    });
  for (auto& t : ts) t.join();
  EXPECT_GE(errors.load(), 1);
  EXPECT_NE(message.find("rank 1 was started with WORLD_SIZE=3, rank 0 with 2"), std::string::npos) << message;
}

TEST(ProcessGroup, AHungRankIsNamedWithinTheTimeout) {
  const int port = test::free_port();
  std::atomic<bool> done{false};
  std::string error;
  on_ranks(2, [&](int r) {
    auto g = ProcessGroup::join(env_for(r, 2, port), milliseconds(1000));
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
  EXPECT_NE(error.find("geometry step 7: rank 1 did not take part within the 1 s timeout"), std::string::npos)
      << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

}  // namespace
}  // namespace spa::dist
