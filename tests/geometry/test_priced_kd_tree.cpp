#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "spa/geometry/priced_kd_tree.h"

namespace spa::geometry {
namespace {

// Best two of cost + price by scanning every object.
PricedKdTree::BestTwo brute_best_two(const std::vector<float>& y, const PricedKdTree& tree, const float* x,
                                     bool squared) {
  PricedKdTree::BestTwo b;
  for (int32_t j = 0; j < tree.size(); ++j) {
    double d2 = 0;
    for (int d = 0; d < 3; ++d) d2 += std::pow(double(x[d]) - y[3 * j + d], 2);
    const double t = (squared ? d2 : std::sqrt(d2)) + tree.price(tree.slot_of(j));
    if (t < b.t1) {
      b.t2 = b.t1;
      b.j2 = b.j1;
      b.t1 = t;
      b.j1 = tree.slot_of(j);
    } else if (t < b.t2) {
      b.t2 = t;
      b.j2 = tree.slot_of(j);
    }
  }
  return b;
}

TEST(PricedKdTree, SlotsArePermutation) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> y(3 * 1000);
  for (auto& v : y) v = u(rng);
  PricedKdTree tree(y.data(), 1000, false, 5);
  std::vector<int> seen(1000, 0);
  for (int32_t s = 0; s < 1000; ++s) {
    ASSERT_EQ(tree.slot_of(tree.index_of(s)), s);
    ++seen[tree.index_of(s)];
  }
  for (int c : seen) EXPECT_EQ(c, 1);
}

TEST(PricedKdTree, BestTwoMatchesBruteForceAsPricesRise) {
  for (bool squared : {false, true}) {
    std::mt19937 rng(squared ? 7 : 8);
    std::uniform_real_distribution<float> u(-1, 1);
    std::uniform_int_distribution<int> pick(0, 2047);
    std::exponential_distribution<double> raise(20.0);
    const int64_t n = 2048;
    std::vector<float> y(3 * n);
    for (auto& v : y) v = u(rng);
    PricedKdTree tree(y.data(), n, squared);
    for (int round = 0; round < 40; ++round) {
      // Uneven prices, as an auction makes them: a few hundred raises per round.
      for (int k = 0; k < 300; ++k) {
        const int32_t s = pick(rng);
        tree.raise_price(s, tree.price(s) + raise(rng));
      }
      double pmin = 1e300;
      for (int32_t s = 0; s < n; ++s) pmin = std::min(pmin, tree.price(s));
      ASSERT_DOUBLE_EQ(tree.min_price(), pmin) << "round " << round;
      for (int q = 0; q < 20; ++q) {
        const float x[3] = {1.3f * u(rng), 1.3f * u(rng), 1.3f * u(rng)};
        const auto ref = brute_best_two(y, tree, x, squared);
        PricedKdTree::BestTwo got;
        tree.best_two(x, got);
        EXPECT_NEAR(got.t1, ref.t1, 1e-6);  // distances in float
        EXPECT_NEAR(got.t2, ref.t2, 1e-6);  // distances in float
        EXPECT_EQ(got.j1, ref.j1);
        // Primed with the true best pair, the search must not count it twice.
        PricedKdTree::BestTwo primed = ref;
        tree.best_two(x, primed);
        EXPECT_EQ(primed.j1, ref.j1);
        EXPECT_NEAR(primed.t2, ref.t2, 1e-6);  // distances in float
      }
    }
  }
}

TEST(PricedKdTree, SearchSkipsMarkedSlots) {
  // The auction's floor search: the best two among the objects *not* on a bidder's list.
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1, 1);
  const int64_t n = 1500;
  std::vector<float> y(3 * n);
  for (auto& v : y) v = u(rng);
  PricedKdTree tree(y.data(), n, false);
  std::exponential_distribution<double> raise(30.0);
  for (int32_t s = 0; s < n; ++s) tree.raise_price(s, raise(rng));
  std::vector<int32_t> mark(n, -1);
  for (int q = 0; q < 50; ++q) {
    const float x[3] = {u(rng), u(rng), u(rng)};
    // Mark the 12 best objects (a list), tagged with the query number.
    std::vector<std::pair<double, int32_t>> all;
    for (int32_t j = 0; j < n; ++j) {
      double d2 = 0;
      for (int d = 0; d < 3; ++d) d2 += std::pow(double(x[d]) - y[3 * j + d], 2);
      all.push_back({std::sqrt(d2) + tree.price(tree.slot_of(j)), tree.slot_of(j)});
    }
    std::sort(all.begin(), all.end());
    for (int k = 0; k < 12; ++k) mark[all[k].second] = q;
    PricedKdTree::BestTwo got;
    tree.best_two(x, got, mark.data(), q);
    EXPECT_EQ(got.j1, all[12].second) << "query " << q;
    EXPECT_NEAR(got.t1, all[12].first, 1e-6);
    EXPECT_NEAR(got.t2, all[13].first, 1e-6);
  }
}

TEST(PricedKdTree, RejectsEmptyInput) {
  float y[3] = {0, 0, 0};
  EXPECT_THROW(PricedKdTree(y, 0, false), std::exception);
}

}  // namespace
}  // namespace spa::geometry
