#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "spa/core/error.h"
#include "spa/data/prefetch.h"

namespace spa::data {
namespace {

TEST(Prefetch, KeepsOrderAndEnds) {
  PrefetchQueue<int> q([](int64_t i) { return static_cast<int>(i * i); }, 50, 3);
  for (int i = 0; i < 50; ++i) {
    auto v = q.next();
    ASSERT_TRUE(v.has_value());
    EXPECT_EQ(*v, i * i);
  }
  EXPECT_FALSE(q.next().has_value());
  EXPECT_FALSE(q.next().has_value());  // stays ended
}

TEST(Prefetch, BoundedAhead) {
  std::atomic<int> produced{0};
  PrefetchQueue<int> q(
      [&](int64_t i) {
        ++produced;
        return static_cast<int>(i);
      },
      100, 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  // The producer fills the queue (2) and may hold one more item in hand.
  EXPECT_LE(produced.load(), 3);
  EXPECT_EQ(*q.next(), 0);
}

TEST(Prefetch, ExceptionPropagatesAfterEarlierItems) {
  PrefetchQueue<int> q(
      [](int64_t i) -> int {
        if (i == 3) SPA_THROW("frame {} is broken", i);
        return static_cast<int>(i);
      },
      10, 4);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(*q.next(), i);
  try {
    q.next();
    FAIL() << "expected the producer's error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 3 is broken"), std::string::npos);
  }
  EXPECT_FALSE(q.next().has_value());
}

TEST(Prefetch, CleanShutdownWhileProducerBlocked) {
  std::atomic<int> produced{0};
  {
    PrefetchQueue<std::vector<float>> q(
        [&](int64_t) {
          ++produced;
          return std::vector<float>(1000, 1.0f);
        },
        1000000, 2);
    EXPECT_EQ(q.next()->size(), 1000u);
  }  // destructor stops and joins while the producer waits for space
  EXPECT_LT(produced.load(), 10);
}

TEST(Prefetch, GeneratorForm) {
  int i = 0;
  PrefetchQueue<int> q([&]() -> std::optional<int> {
    if (i >= 5) return std::nullopt;
    return i++;
  });
  int sum = 0;
  while (auto v = q.next()) sum += *v;
  EXPECT_EQ(sum, 10);
}

}  // namespace
}  // namespace spa::data
