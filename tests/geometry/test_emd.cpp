#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "spa/core/error.h"
#include "spa/geometry/emd.h"
#include "spa/geometry/emd_json.h"

namespace spa::geometry {
namespace {

double mean_cost(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& phi, bool squared = false) {
  auto d2 = (x - y.index_select(1, phi[0]).reshape_as(x)).pow(2).sum(-1);
  return (squared ? d2 : d2.sqrt()).mean().item<double>();
}

// Optimal mean cost by trying every permutation (n <= 8).
double brute_force_optimum(const torch::Tensor& x, const torch::Tensor& y, bool squared) {
  const int64_t n = x.size(1);
  std::vector<int64_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  auto D = torch::cdist(x[0].to(torch::kFloat64), y[0].to(torch::kFloat64));
  if (squared) D = D.pow(2);
  auto a = D.accessor<double, 2>();
  double best = 1e300;
  do {
    double c = 0;
    for (int64_t i = 0; i < n; ++i) c += a[i][perm[i]];
    best = std::min(best, c);
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best / n;
}

// m random points on the unit sphere, [1,m,3] (from the global torch seed).
torch::Tensor sphere_points(int64_t m) {
  auto v = torch::randn({1, m, 3});
  return v / v.norm(2, -1, true);
}

bool is_permutation(const torch::Tensor& phi, int64_t n) {
  auto v = phi.flatten().to(torch::kCPU);
  std::vector<int64_t> s(v.data_ptr<int64_t>(), v.data_ptr<int64_t>() + v.numel());
  std::sort(s.begin(), s.end());
  for (int64_t i = 0; i < n; ++i)
    if (s[i] != i) return false;
  return true;
}

TEST(EmdOptions, FromJsonSetsKeysAndRejectsUnknownOnes) {
  const EmdOptions o = emd_options_from_json(Json{{"method", "msn"},
                                                  {"eps_final", 0.01},
                                                  {"keep_happy", false},
                                                  {"certificate_slack", 2.5},
                                                  {"list_growth", 4}});
  EXPECT_EQ(o.method, "msn");
  EXPECT_DOUBLE_EQ(o.eps_final, 0.01);
  EXPECT_FALSE(o.keep_happy);
  EXPECT_DOUBLE_EQ(o.certificate_slack, 2.5);
  EXPECT_EQ(o.list_growth, 4);
  EXPECT_EQ(o.candidates, EmdOptions{}.candidates);  // untouched keys keep the defaults
  try {
    emd_options_from_json(Json{{"eps_fnal", 0.01}});
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("eps_fnal"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("eps_final"), std::string::npos) << "lists the valid keys: " << e.what();
  }
  EXPECT_THROW(emd_options_from_json(Json::array()), Error);
}

TEST(Emd, ExactMatchesBruteForcePermutations) {
  torch::manual_seed(10);
  for (int trial = 0; trial < 6; ++trial) {
    const int64_t n = 3 + trial % 5;  // 3..7
    auto x = torch::rand({1, n, 3}), y = torch::rand({1, n, 3});
    for (bool squared : {false, true}) {
      auto phi = exact_assignment(x, y, squared ? "squared" : "euclidean");
      ASSERT_TRUE(is_permutation(phi, n));
      EXPECT_NEAR(mean_cost(x, y, phi, squared), brute_force_optimum(x, y, squared), 1e-6) << "n " << n;
      EmdOptions o;
      o.cost = squared ? "squared" : "euclidean";
      o.eps_final = 1e-4;
      auto ours = emd_assignment(x, y, o);
      ASSERT_TRUE(is_permutation(ours, n));
      EXPECT_NEAR(mean_cost(x, y, ours, squared), brute_force_optimum(x, y, squared), 1e-4) << "n " << n;
    }
  }
}

TEST(Emd, AuctionNearExactOnSurfaceLikeSets) {
  // Two independent samples of a sphere shell, one slightly deformed: like prediction vs scan.
  torch::manual_seed(11);
  const int64_t n = 600;
  auto x = sphere_points(n) * 1.02 + 0.01 * torch::randn({1, n, 3});
  auto y = sphere_points(n);
  EmdStats st;
  auto phi = emd_assignment(x, y, {}, &st);
  ASSERT_TRUE(is_permutation(phi, n));
  EXPECT_EQ(st.greedy_repaired, 0);
  EXPECT_GT(st.phases, 1);
  auto ex = exact_assignment(x, y);
  ASSERT_TRUE(is_permutation(ex, n));
  const double ours = mean_cost(x, y, phi), opt = mean_cost(x, y, ex);
  EXPECT_GE(ours, opt * (1 - 1e-6));
  EXPECT_LT(ours, opt * 1.01) << "ours " << ours << " exact " << opt;
  // the dual bound from the final prices is a certified lower bound on the optimum
  EmdOptions bound;
  bound.dual_bound = true;
  EmdStats sb;
  emd_assignment(x, y, bound, &sb);
  EXPECT_LE(sb.lower_bound, opt * (1 + 1e-6));
  EXPECT_GT(sb.lower_bound, opt * 0.99);
  // a tiny candidate list forces the global search and must still give an eps-optimal result
  EmdOptions small;
  small.candidates = 2;
  EmdStats st2;
  auto phi2 = emd_assignment(x, y, small, &st2);
  ASSERT_TRUE(is_permutation(phi2, n));
  EXPECT_GT(st2.fallback_searches, 0);
  EXPECT_LT(mean_cost(x, y, phi2), opt * 1.01);
}

TEST(Emd, PhaseLogAccountsForEveryBid) {
  torch::manual_seed(5);
  const int64_t n = 1000;
  auto x = sphere_points(n) * 1.05;
  auto y = sphere_points(n);
  EmdStats st;
  emd_assignment(x, y, {}, &st);
  ASSERT_EQ(static_cast<int>(st.phase_log.size()), st.phases);
  int64_t bids = 0, searches = 0;
  for (size_t k = 0; k < st.phase_log.size(); ++k) {
    const EmdPhase& p = st.phase_log[k];
    bids += p.bids;
    searches += p.searches;
    EXPECT_GE(p.bids, p.started) << "phase " << k;  // every re-auctioned person bids at least once
    EXPECT_LE(p.tail_bids, p.bids);
    EXPECT_GE(p.seconds, 0);
    if (k > 0) EXPECT_LT(p.eps, st.phase_log[k - 1].eps);
  }
  EXPECT_EQ(st.phase_log.front().started, n);  // the first phase auctions everyone
  EXPECT_DOUBLE_EQ(st.phase_log.back().eps, EmdOptions{}.eps_final);
  EXPECT_EQ(bids, st.bids);
  EXPECT_EQ(searches, st.fallback_searches);
  // A batch of two identical items: the logs add up by phase index.
  EmdStats sb;
  emd_assignment(torch::cat({x, x}), torch::cat({y, y}), {}, &sb);
  ASSERT_EQ(sb.phase_log.size(), st.phase_log.size());
  for (size_t k = 0; k < st.phase_log.size(); ++k) {
    EXPECT_EQ(sb.phase_log[k].bids, 2 * st.phase_log[k].bids);
    EXPECT_EQ(sb.phase_log[k].tail_bids, 2 * st.phase_log[k].tail_bids);
  }
  // Two calls sharing one EmdStats add up the same way, through the single-set solver too.
  EmdStats sc;
  const auto xc = x[0].contiguous(), yc = y[0].contiguous();
  for (int call = 0; call < 2; ++call)
    detail::auction_assign(xc.data_ptr<float>(), yc.data_ptr<float>(), n, EmdOptions{}, &sc);
  ASSERT_EQ(sc.phase_log.size(), st.phase_log.size());
  for (size_t k = 0; k < st.phase_log.size(); ++k) EXPECT_EQ(sc.phase_log[k].bids, 2 * st.phase_log[k].bids);
}

TEST(Emd, FloorCertificateKeepsTheGuaranteeAndSavesSearches) {
  // A template far from its scan (y widened and shifted by several spacings), so the optimal
  // partners often lie outside the 16-nearest lists and the floors must send bids to a search.
  // The certified lists must give the guarantee of emd.h (mean <= optimum x (1 + (1 + slack)
  // eps_final), since the eps scale is at most the optimum) whatever the slack, and with the
  // default slack most bids must need no search. A tiny list_growth forces the no-room path (an
  // exact search without growing the list).
  torch::manual_seed(15);
  const int64_t n = 1500;
  auto x = sphere_points(n) + 0.02 * torch::randn({1, n, 3});
  auto y = sphere_points(n) * torch::tensor({1.1f, 1.0f, 1.1f}) + torch::tensor({0.15f, 0.0f, 0.0f});
  const double opt = mean_cost(x, y, exact_assignment(x, y));
  struct Case {
    double slack;
    int growth;
    double eps_final;
  };
  for (const Case c : {Case{0, 32, 0.01}, Case{9, 32, 0.001}, Case{9, 2, 0.001}, Case{50, 32, 0.0002}}) {
    EmdOptions o;
    o.certificate_slack = c.slack;
    o.list_growth = c.growth;
    o.eps_final = c.eps_final;
    EmdStats st;
    auto phi = emd_assignment(x, y, o, &st);
    ASSERT_TRUE(is_permutation(phi, n)) << "slack " << c.slack;
    EXPECT_EQ(st.greedy_repaired, 0);
    const double ours = mean_cost(x, y, phi);
    EXPECT_GE(ours, opt * (1 - 1e-6));
    EXPECT_LE(ours, opt * (1 + (1 + c.slack) * c.eps_final) + 1e-7)
        << "slack " << c.slack << " growth " << c.growth << ": ours " << ours << " exact " << opt;
    if (c.slack == 9 && c.growth == 32) EXPECT_LT(st.fallback_searches, st.bids / 4) << st.bids << " bids";
  }
  EmdOptions bad;
  bad.certificate_slack = -1;
  EXPECT_THROW(emd_assignment(x, y, bad), Error);
  bad = EmdOptions{};
  bad.list_growth = 1;
  EXPECT_THROW(emd_assignment(x, y, bad), Error);
}

TEST(Emd, AuctionNearExactOnMismatchedSets) {
  // A posed template far from its scan (training's early steps): y is x's shape widened by 15 %
  // and shifted by several nearest-neighbour spacings; with and without keeping eps-happy pairs
  // across phases.
  torch::manual_seed(14);
  const int64_t n = 500;
  auto v = torch::randn({1, n, 3});
  auto x = v / v.norm(2, -1, true);
  auto w = torch::randn({1, n, 3});
  auto y = w / w.norm(2, -1, true) * torch::tensor({1.15f, 1.0f, 1.15f}) + torch::tensor({0.2f, 0.0f, 0.0f});
  auto ex = exact_assignment(x, y);
  const double opt = mean_cost(x, y, ex);
  for (bool keep : {true, false}) {
    EmdOptions o;
    o.keep_happy = keep;
    EmdStats st;
    auto phi = emd_assignment(x, y, o, &st);
    ASSERT_TRUE(is_permutation(phi, n)) << "keep " << keep;
    EXPECT_EQ(st.greedy_repaired, 0);
    EXPECT_GE(mean_cost(x, y, phi), opt * (1 - 1e-6));
    EXPECT_LT(mean_cost(x, y, phi), opt * 1.01) << "keep " << keep;
  }
}

TEST(Emd, MsnPortIsBiasedAndNotBijective) {
  torch::manual_seed(12);
  const int64_t n = 1024;
  auto x = torch::rand({1, n, 3}), y = torch::rand({1, n, 3});
  auto msn = auction_msn(x, y, 0.002, 50);
  auto frac = distinct_fraction(msn, n).item<double>();
  EXPECT_LT(frac, 1.0);  // the last round assigns without eviction
  EXPECT_GT(frac, 0.8);
  auto ex = exact_assignment(x, y);
  EXPECT_EQ(distinct_fraction(ex, n).item<double>(), 1.0);
  EXPECT_LT(mean_cost(x, y, msn), mean_cost(x, y, ex));  // duplicates bias it low
  // with enough rounds every point gets its own target
  auto msn_long = auction_msn(x.narrow(1, 0, 64), y.narrow(1, 0, 64), 0.01, 2000);
  EXPECT_EQ(distinct_fraction(msn_long, 64).item<double>(), 1.0);
}

TEST(Emd, UnequalSizesBatchAndDegenerateInput) {
  torch::manual_seed(13);
  auto x = torch::rand({2, 50, 3}), y = torch::rand({2, 80, 3});
  auto phi = emd_assignment(x, y);
  ASSERT_EQ(phi.sizes(), (std::vector<int64_t>{2, 50}));
  EXPECT_EQ(distinct_fraction(phi, 80).min().item<double>(), 1.0);  // x matched into a subset of y
  auto phi2 = emd_assignment(y, x);  // N > M: subsample y side, the rest take nearest
  ASSERT_EQ(phi2.sizes(), (std::vector<int64_t>{2, 80}));
  EXPECT_GE(phi2.min().item<int64_t>(), 0);
  EXPECT_LT(phi2.max().item<int64_t>(), 50);
  EXPECT_EQ(distinct_fraction(phi2, 50).min().item<double>(), 50.0 / 80.0);
  // deterministic for a seed
  EXPECT_TRUE(torch::equal(emd_assignment(y, x), phi2));
  // coincident points and identical sets
  auto same = torch::zeros({1, 10, 3});
  auto p = emd_assignment(same, same);
  EXPECT_TRUE(is_permutation(p, 10));
  auto id = emd_assignment(x, x);
  EXPECT_TRUE(torch::equal(id, torch::arange(50).unsqueeze(0).expand({2, 50})));
  EXPECT_EQ(emd_assignment(torch::rand({1, 1, 3}), torch::rand({1, 1, 3})).item<int64_t>(), 0);
  EXPECT_EQ(emd_assignment(torch::rand({1, 0, 3}), torch::rand({1, 4, 3})).numel(), 0);
  EXPECT_THROW(emd_assignment(torch::rand({1, 3, 3}), torch::rand({1, 0, 3})), std::exception);
  EmdOptions bad;
  bad.method = "sinkhorn";
  EXPECT_THROW(emd_assignment(x, y, bad), std::exception);
}

}  // namespace
}  // namespace spa::geometry
