#include "spa/geometry/emd.h"

#include <ATen/Parallel.h>
#include <lemon/network_simplex.h>
#include <lemon/smart_graph.h>

#include <cmath>
#include <atomic>
#include <limits>
#include <numeric>
#include <random>

#include "spa/core/error.h"
#include "spa/core/stopwatch.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/priced_kd_tree.h"

namespace spa::geometry {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

inline float sqdist3(const float* a, const float* b) {
  const float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// The auction's bidder lists: each person's K nearest objects, grown by the objects a search
// finds outside the list, and `floor`, a lower bound on the reduced cost c_ij + p_j of every
// object *outside* the list. Forward-auction prices only rise, so a floor, once computed, stays
// valid for the rest of the solve; a bid whose list second best t2 is within `slack` of the floor
// is certified without a search (it is then slack-exact: the person ends (eps + slack)-happy).
// The old certificate used the global lowest price, which stays near zero while prices near the
// bidder rise, so 98 % of bids needed a search (BENCHMARKS "kernels").
struct BidderLists {
  struct Entry {
    int32_t slot;
    float cost;
  };
  int capacity = 0;
  std::vector<Entry> entries;  // [n * capacity], the first len[i] of row i in use
  std::vector<int32_t> len;
  std::vector<double> floor;
  std::vector<int32_t> mark;  // scratch: slots on the list being searched around (tag = person)
};

BidderLists bidder_lists(const float* x, const PricedKdTree& tree, int64_t n, int K, int growth, bool squared) {
  BidderLists L;
  L.capacity = K + growth;
  L.entries.resize(n * L.capacity);
  L.len.assign(n, K);
  L.floor.resize(n);
  L.mark.assign(growth > 0 ? n : 0, -1);  // only a list that can grow is ever searched around
  // Neighbours in slot order: the tree stores its points contiguously by slot, so a KD-tree
  // over that buffer returns slots directly.
  const KdTree knn(tree.point(0), n);
  const int q = static_cast<int>(std::min<int64_t>(K + 1, n));  // one more: the first floor
  at::parallel_for(0, n, 256, [&](int64_t begin, int64_t end) {
    std::vector<int64_t> id(q);
    std::vector<float> d2(q);
    for (int64_t i = begin; i < end; ++i) {
      knn.knn(x + 3 * i, q, id.data(), d2.data());
      for (int k = 0; k < K; ++k)
        L.entries[i * L.capacity + k] = {static_cast<int32_t>(id[k]), squared ? d2[k] : std::sqrt(d2[k])};
      // Every object outside the list costs at least the (K+1)-th neighbour's cost, at price 0.
      L.floor[i] = q > K ? (squared ? d2[K] : std::sqrt(d2[K])) : kInf;
    }
  });
  return L;
}

PricedKdTree::BestTwo list_best_two(const BidderLists& L, int64_t i, const std::vector<double>& price) {
  PricedKdTree::BestTwo b;
  const BidderLists::Entry* e = L.entries.data() + i * L.capacity;
  for (int k = 0, m = L.len[i]; k < m; ++k) b.offer(e[k].cost + price[e[k].slot], e[k].slot);
  return b;
}

// The exact best two objects of person i at the tree's prices, without touching the lists (so
// it is safe in MSN's parallel bids): the list when its second best is within the floor, else a
// search of everything. Returns true when the tree was searched.
bool exact_best_two(const PricedKdTree& tree, const BidderLists& L, const float* xi, int64_t i,
                    PricedKdTree::BestTwo& b) {
  b = list_best_two(L, i, tree.prices());
  if (b.t2 <= L.floor[i]) return false;
  tree.best_two(xi, b);
  return true;
}

// The bid of person i: its list's best two, certified by the floor, else a search of the objects
// outside the list that refreshes the floor and adds the ones that beat the list's t2 (at most
// two per search). Returns true when the tree was searched.
bool certified_best_two(const PricedKdTree& tree, BidderLists& L, const float* xi, int32_t i, double slack,
                        bool squared, PricedKdTree::BestTwo& b) {
  b = list_best_two(L, i, tree.prices());
  if (b.t2 <= L.floor[i] + slack) return false;
  BidderLists::Entry* e = L.entries.data() + static_cast<int64_t>(i) * L.capacity;
  int& m = L.len[i];
  if (m + 2 > L.capacity) {  // no room to grow: an exact search over everything, floor unchanged
    tree.best_two(xi, b);
    return true;
  }
  for (int k = 0; k < m; ++k) L.mark[e[k].slot] = i;
  PricedKdTree::BestTwo out;  // best two outside the list
  tree.best_two(xi, out, L.mark.data(), i);
  for (int k = 0; k < m; ++k) L.mark[e[k].slot] = -1;
  int added = 0;
  for (auto [t, j] : {std::pair{out.t1, out.j1}, std::pair{out.t2, out.j2}}) {
    if (j < 0 || !(t < b.t2)) continue;
    const float* p = tree.point(j);
    const float d2 = sqdist3(xi, p);
    e[m++] = {j, squared ? d2 : std::sqrt(d2)};
    ++added;
  }
  // What is left outside costs at least the best outside object not added.
  L.floor[i] = added ? out.t2 : out.t1;
  if (added) b = list_best_two(L, i, tree.prices());
  return true;
}

// Adds a phase log into another by phase index (batch items and calls run the same eps schedule).
void add_phase_log(std::vector<EmdPhase>& into, const std::vector<EmdPhase>& from) {
  if (into.size() < from.size()) into.resize(from.size());
  for (size_t k = 0; k < from.size(); ++k) {
    EmdPhase& p = into[k];
    const EmdPhase& q = from[k];
    p.eps = q.eps;
    p.started += q.started;
    p.bids += q.bids;
    p.tail_bids += q.tail_bids;
    p.searches += q.searches;
    p.seconds += q.seconds;
  }
}

// Greedy completion: each unassigned person takes the cheapest free object (bijection repair).
int64_t greedy_complete(const float* x, const float* y, int64_t n, bool squared, std::vector<int32_t>& assign,
                        std::vector<int32_t>& owner) {
  std::vector<int32_t> persons, objects;
  for (int64_t i = 0; i < n; ++i)
    if (assign[i] < 0) persons.push_back(static_cast<int32_t>(i));
  for (int64_t j = 0; j < n; ++j)
    if (owner[j] < 0) objects.push_back(static_cast<int32_t>(j));
  SPA_CHECK(persons.size() == objects.size(), "emd: internal error: {} free persons but {} free objects",
            persons.size(), objects.size());
  std::vector<char> taken(objects.size(), 0);
  for (int32_t i : persons) {
    float best = std::numeric_limits<float>::infinity();
    int64_t bk = -1;
    for (size_t k = 0; k < objects.size(); ++k) {
      if (taken[k]) continue;
      const float d = sqdist3(x + 3 * i, y + 3 * objects[k]);
      if (d < best) {
        best = d;
        bk = static_cast<int64_t>(k);
      }
    }
    taken[bk] = 1;
    assign[i] = objects[bk];
    owner[objects[bk]] = i;
  }
  (void)squared;  // the nearest object is the same for both costs
  return static_cast<int64_t>(persons.size());
}

}  // namespace

namespace detail {

std::vector<int32_t> auction_assign(const float* x, const float* y, int64_t n, const EmdOptions& o, EmdStats* s) {
  std::vector<int32_t> assign(n, -1), owner(n, -1);
  if (n == 0) return assign;
  if (n == 1) return {0};
  SPA_CHECK(o.eps_final > 0 && o.eps_start >= o.eps_final && o.eps_factor > 1,
            "emd auction: need eps_start >= eps_final > 0 and eps_factor > 1 (got {}, {}, {})", o.eps_start,
            o.eps_final, o.eps_factor);
  SPA_CHECK(o.certificate_slack >= 0 && o.list_growth >= 2,
            "emd auction: need certificate_slack >= 0 and list_growth >= 2 (got {}, {})", o.certificate_slack,
            o.list_growth);
  const bool squared = o.cost == "squared";
  const int K = static_cast<int>(std::min<int64_t>(std::max(o.candidates, 2), n));
  // Objects live in the priced tree's slot order from here on (assign/owner/lists hold slots).
  PricedKdTree tree(y, n, squared);
  BidderLists lists = bidder_lists(x, tree, n, K, o.list_growth, squared);
  // Cost scale: the mean nearest-neighbour cost (guarded for coincident sets).
  double scale = 0, extent = 0;
  for (int64_t i = 0; i < n; ++i) scale += lists.entries[i * lists.capacity].cost;
  scale /= n;
  for (int64_t i = 0; i < 3 * n; ++i) extent = std::max({extent, std::abs(double(x[i])), std::abs(double(y[i]))});
  scale = std::max({scale, 1e-7 * (squared ? extent * extent : extent), 1e-30});
  const double eps_final = o.eps_final * scale;
  double eps = o.eps_start * scale;
  // Persons bid in the order of their nearest object's slot: consecutive bids touch nearby memory.
  std::vector<int32_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    return lists.entries[a * lists.capacity].slot < lists.entries[b * lists.capacity].slot;
  });
  std::vector<int32_t> queue(n);
  int64_t bids = 0, fallback = 0;
  int phases = 0;
  bool budget_hit = false;
  std::vector<EmdPhase> log;
  const int64_t tail_at = n / 200;  // "tail": at most 0.5 % of the persons left (EmdPhase::tail_bids)
  const int64_t budget = static_cast<int64_t>(o.max_bids_per_point * static_cast<double>(n)) + n;
  while (true) {
    const bool last = eps <= eps_final * (1 + 1e-9);
    if (last) eps = eps_final;
    const double slack = o.certificate_slack * eps;
    ++phases;
    const auto phase_t0 = Clock::now();
    const int64_t phase_searches0 = fallback;
    // A new phase keeps every pair that is already eps-happy at the new eps (its object is within
    // eps of the bidder's best at the current prices) and re-auctions only the others; a full
    // reset would re-bid all n persons each phase. The check is read-only, so it runs in parallel.
    std::vector<char> keep(n, 0);
    if (phases > 1 && o.keep_happy) {
      at::parallel_for(0, n, 512, [&](int64_t b0, int64_t e0) {
        for (int64_t i = b0; i < e0; ++i) {
          const int32_t j = assign[i];
          if (j < 0) continue;
          // The best over all objects is at least min(list best, floor): no search needed (a
          // pair this cannot certify re-bids instead, which costs less than a search here).
          const PricedKdTree::BestTwo b = list_best_two(lists, i, tree.prices());
          const double best = std::min(b.t1, lists.floor[i] + slack);
          const double d2 = sqdist3(x + 3 * i, tree.point(j));
          keep[i] = (squared ? d2 : std::sqrt(d2)) + tree.price(j) <= best + eps;
        }
      });
    }
    std::fill(owner.begin(), owner.end(), -1);
    int64_t head = 0, count = 0;  // FIFO ring of unassigned persons
    for (int32_t i : order) {
      if (keep[i]) {
        owner[assign[i]] = i;
      } else {
        assign[i] = -1;
        queue[count++] = i;
      }
    }
    int64_t phase_bids = 0, tail_bids = 0;
    const int64_t started = count;
    while (count > 0) {
      if (phase_bids >= budget) {
        budget_hit = true;
        break;
      }
      if (count <= tail_at) ++tail_bids;
      const int32_t i = queue[head];
      head = (head + 1 == n) ? 0 : head + 1;
      --count;
      PricedKdTree::BestTwo b;
      if (certified_best_two(tree, lists, x + 3 * i, i, slack, squared, b)) ++fallback;
      // Gauss-Seidel bid: raise the price by the bidder's margin + eps, evict the old owner.
      tree.raise_price(b.j1, tree.price(b.j1) + (b.t2 - b.t1) + eps);
      const int32_t prev = owner[b.j1];
      owner[b.j1] = i;
      assign[i] = b.j1;
      if (prev >= 0) {
        assign[prev] = -1;
        queue[(head + count) % n] = prev;
        ++count;
      }
      ++phase_bids;
    }
    bids += phase_bids;
    log.push_back({eps / scale, started, phase_bids, tail_bids, fallback - phase_searches0, since(phase_t0)});
    if (budget_hit || last) break;
    eps /= o.eps_factor;
  }
  int64_t repaired = 0;
  if (budget_hit) {
    // greedy_complete works on coordinates: hand it the objects in slot order.
    std::vector<float> ys(3 * n);
    for (int64_t j = 0; j < n; ++j)
      for (int d = 0; d < 3; ++d) ys[3 * j + d] = y[3 * tree.index_of(static_cast<int32_t>(j)) + d];
    repaired = greedy_complete(x, ys.data(), n, squared, assign, owner);
  }
  if (s && o.dual_bound) {
    // Weak duality with u_i = min_j (c_ij + p_j), v_j = -p_j (u_i + v_j <= c_ij): a certified
    // lower bound on the optimum, however the auction ended.
    std::vector<double> u(n);
    at::parallel_for(0, n, 256, [&](int64_t b0, int64_t e) {
      for (int64_t i = b0; i < e; ++i) {
        PricedKdTree::BestTwo b = list_best_two(lists, i, tree.prices());
        tree.best_two(x + 3 * i, b);
        u[i] = b.t1;
      }
    });
    double lb = 0;
    for (int64_t i = 0; i < n; ++i) lb += u[i] - tree.price(static_cast<int32_t>(i));
    s->lower_bound += lb / static_cast<double>(n);
  }
  for (auto& j : assign) j = tree.index_of(j);
  if (s) {
    s->bids += bids;
    s->fallback_searches += fallback;
    s->greedy_repaired += repaired;
    s->phases = std::max(s->phases, phases);
    add_phase_log(s->phase_log, log);
  }
  return assign;
}

std::vector<int32_t> msn_assign(const float* x, const float* y, int64_t n, double eps, int iterations, EmdStats* s) {
  std::vector<int32_t> assignment(n, -1), assignment_inv(n, -1);
  if (n == 0) return assignment;
  const int K = static_cast<int>(std::min<int64_t>(16, n));
  // MSN bids with value 3 - |x - y| - price; the best pair of that is the best pair of |x - y| + price,
  // found exactly (list or priced-tree search) so this equals MSN's dense bid. Objects are slots.
  // MSN's prices only rise too, so the lists' first floors stay valid; the lists never grow.
  PricedKdTree tree(y, n, /*squared=*/false);
  const BidderLists lists = bidder_lists(x, tree, n, K, /*growth=*/0, /*squared=*/false);
  std::vector<int32_t> bid(n, -1);
  std::vector<double> inc(n, 0.0), max_inc(n, 0.0);
  std::vector<int32_t> max_idx(n, -1), unass;
  std::atomic<int64_t> fallback{0};
  int64_t bids = 0;
  for (int it = 0; it < iterations; ++it) {
    const bool last = it == iterations - 1;
    unass.clear();
    for (int64_t i = 0; i < n; ++i)
      if (assignment[i] < 0) unass.push_back(static_cast<int32_t>(i));
    if (unass.empty()) continue;
    // Jacobi: every unassigned point bids against the same prices (parallel, like the CUDA kernel).
    at::parallel_for(0, static_cast<int64_t>(unass.size()), 64, [&](int64_t b0, int64_t e) {
      for (int64_t u = b0; u < e; ++u) {
        const int32_t i = unass[u];
        PricedKdTree::BestTwo b;
        if (exact_best_two(tree, lists, x + 3 * i, i, b)) ++fallback;
        if (!std::isfinite(b.t2)) b.t2 = b.t1 + 1e9 - 3;  // MSN: better starts at -1e9
        bid[i] = b.j1;
        inc[i] = (b.t2 - b.t1) + eps;  // best - better + eps
      }
    });
    bids += static_cast<int64_t>(unass.size());
    if (last) {
      // MSN's last round: every bidder takes its object, no eviction (targets may repeat).
      for (int32_t i : unass) assignment[i] = bid[i];
      break;
    }
    for (int32_t i : unass) {
      const int32_t j = bid[i];
      if (max_idx[j] < 0 || inc[i] > max_inc[j]) {  // ties: the lowest index wins (CUDA: any)
        max_inc[j] = inc[i];
        max_idx[j] = i;
      }
    }
    for (int32_t i : unass) {
      const int32_t j = bid[i];
      if (max_idx[j] != i) continue;
      const int32_t old = assignment_inv[j];
      if (old >= 0) assignment[old] = -1;
      assignment[i] = j;
      assignment_inv[j] = i;
      tree.raise_price(j, tree.price(j) + max_inc[j]);
    }
    for (int32_t i : unass) max_idx[bid[i]] = -1;
  }
  for (auto& j : assignment)
    if (j >= 0) j = tree.index_of(j);
  if (s) {
    s->bids += bids;
    s->fallback_searches += fallback.load();
    s->phases = std::max(s->phases, iterations);
  }
  return assignment;
}

std::vector<int32_t> exact_assign(const float* x, const float* y, int64_t n, bool squared, EmdStats* s) {
  std::vector<int32_t> result(n, -1);
  if (n == 0) return result;
  if (n == 1) return {0};
  SPA_CHECK(n <= 20000, "exact_assignment: n = {} is too large for the exact solver (max 20000)", n);
  auto cost_of = [&](int64_t i, int64_t j) {
    const double d2 = sqdist3(x + 3 * i, y + 3 * j);
    return squared ? d2 : std::sqrt(d2);
  };
  double cmax = 0;
  for (int64_t i = 0; i < n; ++i) cmax = std::max(cmax, cost_of(i, i));
  for (int64_t i = 0; i < n; ++i) cmax = std::max(cmax, cost_of(0, i));
  cmax = std::max(cmax * 4, 1e-30);  // bound on any pair via the triangle inequality (x4 covers squared)
  const double scale = 1e9 / cmax;   // integer costs: the optimum is exact up to n / (2 scale)
  auto icost = [&](int64_t i, int64_t j) { return static_cast<int64_t>(std::llround(cost_of(i, j) * scale)); };
  // Arc set: K nearest + the identity matching (feasible), then arcs with negative reduced cost.
  KdTree tree(y, n);
  const int K = static_cast<int>(std::min<int64_t>(24, n));
  std::vector<std::vector<int32_t>> arcs(n);
  {
    std::vector<int64_t> id(K);
    std::vector<float> d2(K);
    for (int64_t i = 0; i < n; ++i) {
      tree.knn(x + 3 * i, K, id.data(), d2.data());
      for (int k = 0; k < K; ++k) arcs[i].push_back(static_cast<int32_t>(id[k]));
      if (std::find(arcs[i].begin(), arcs[i].end(), i) == arcs[i].end()) arcs[i].push_back(static_cast<int32_t>(i));
    }
  }
  using G = lemon::SmartDigraph;
  for (int round = 1; round <= 50; ++round) {
    G g;
    g.reserveNode(static_cast<int>(2 * n));
    std::vector<G::Node> nodes;
    for (int64_t k = 0; k < 2 * n; ++k) nodes.push_back(g.addNode());
    G::ArcMap<int64_t> cost(g);
    G::NodeMap<int> supply(g);
    std::vector<std::pair<G::Arc, std::pair<int32_t, int32_t>>> arc_list;
    for (int64_t i = 0; i < n; ++i) {
      supply[nodes[i]] = 1;
      supply[nodes[n + i]] = -1;
      for (int32_t j : arcs[i]) {
        auto a = g.addArc(nodes[i], nodes[n + j]);
        cost[a] = icost(i, j);
        arc_list.push_back({a, {static_cast<int32_t>(i), j}});
      }
    }
    using Simplex = lemon::NetworkSimplex<G, int, int64_t>;
    Simplex ns(g);
    ns.costMap(cost).supplyMap(supply);
    auto status = ns.run();
    SPA_CHECK(status == Simplex::OPTIMAL,
              "exact_assignment: LEMON network simplex did not find an optimum (status {})", int(status));
    std::vector<int64_t> pi(2 * n);
    for (int64_t k = 0; k < 2 * n; ++k) pi[k] = ns.potential(nodes[k]);
    // Reduced cost c + pi(u) - pi(v) is 0 on arcs that carry flow; detect LEMON's sign convention there.
    int sign = 1;
    for (const auto& [a, ij] : arc_list) {
      if (ns.flow(a) > 0) {
        result[ij.first] = ij.second;
        if (cost[a] + pi[ij.first] - pi[n + ij.second] != 0) sign = -1;
      }
    }
    if (s) s->exact_rounds = std::max(s->exact_rounds, round);
    // Optimality over the full dense problem: no pair may have a negative reduced cost.
    int64_t added = 0;
    for (int64_t i = 0; i < n; ++i) {
      std::vector<std::pair<int64_t, int32_t>> neg;
      for (int64_t j = 0; j < n; ++j) {
        const int64_t rc = icost(i, j) + sign * (pi[i] - pi[n + j]);
        if (rc < 0) neg.push_back({rc, static_cast<int32_t>(j)});
      }
      if (neg.empty()) continue;
      std::sort(neg.begin(), neg.end());
      for (size_t k = 0; k < std::min<size_t>(neg.size(), 16); ++k) {
        if (std::find(arcs[i].begin(), arcs[i].end(), neg[k].second) == arcs[i].end()) {
          arcs[i].push_back(neg[k].second);
          ++added;
        }
      }
    }
    if (added == 0) return result;
  }
  SPA_THROW("exact_assignment: arc generation did not converge in 50 rounds (n = {})", n);
}

}  // namespace detail

namespace {

enum class Method { Auction, Msn, Exact };

torch::Tensor solve_batch(const torch::Tensor& x, const torch::Tensor& y, Method method, const EmdOptions& o,
                          EmdStats* stats) {
  SPA_CHECK(x.defined() && y.defined(), "emd_assignment: undefined input");
  SPA_CHECK(x.dim() == 3 && x.size(2) == 3, "emd_assignment: x must be [B,N,3], got {}", c10::str(x.sizes()));
  SPA_CHECK(y.dim() == 3 && y.size(2) == 3, "emd_assignment: y must be [B,M,3], got {}", c10::str(y.sizes()));
  SPA_CHECK(x.size(0) == y.size(0), "emd_assignment: batch sizes differ: x {} vs y {}", x.size(0), y.size(0));
  SPA_CHECK(o.cost == "euclidean" || o.cost == "squared",
            "emd_assignment: cost must be \"euclidean\" or \"squared\", got \"{}\"", o.cost);
  const int64_t B = x.size(0), N = x.size(1), M = y.size(1);
  SPA_CHECK(N == 0 || M > 0, "emd_assignment: y is empty but x has {} points", N);
  const auto t0 = Clock::now();
  torch::NoGradGuard no_grad;
  auto xc = x.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  auto yc = y.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  auto phi = torch::empty({B, N}, torch::kInt64);
  std::vector<EmdStats> per(B);
  at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      const float* xb = xc[b].data_ptr<float>();
      const float* yb = yc[b].data_ptr<float>();
      int64_t* out = phi[b].data_ptr<int64_t>();
      const int64_t n = std::min(N, M);
      if (n == 0) continue;
      // Subsampling rule for unequal sizes (emd.h): seeded permutation of the larger set.
      std::vector<int64_t> sel;
      std::vector<float> sub;
      const float* xs = xb;
      const float* ys = yb;
      if (N != M) {
        const int64_t big = std::max(N, M);
        sel.resize(big);
        std::iota(sel.begin(), sel.end(), 0);
        std::mt19937_64 rng(o.seed + static_cast<uint64_t>(b));
        std::shuffle(sel.begin(), sel.end(), rng);
        sel.resize(n);
        const float* src = N > M ? xb : yb;
        sub.resize(3 * n);
        for (int64_t k = 0; k < n; ++k)
          for (int d = 0; d < 3; ++d) sub[3 * k + d] = src[3 * sel[k] + d];
        (N > M ? xs : ys) = sub.data();
      }
      std::vector<int32_t> a;
      if (method == Method::Auction)
        a = detail::auction_assign(xs, ys, n, o, &per[b]);
      else if (method == Method::Msn)
        a = detail::msn_assign(xs, ys, n, o.msn_eps, o.msn_iterations, &per[b]);
      else
        a = detail::exact_assign(xs, ys, n, o.cost == "squared", &per[b]);
      if (N == M) {
        for (int64_t i = 0; i < n; ++i) out[i] = a[i];
      } else if (M > N) {
        for (int64_t i = 0; i < n; ++i) out[i] = sel[a[i]];
      } else {
        std::vector<char> chosen(N, 0);
        for (int64_t k = 0; k < n; ++k) {
          out[sel[k]] = a[k];
          chosen[sel[k]] = 1;
        }
        KdTree tree(yb, M);  // the x points left out take their nearest y
        for (int64_t i = 0; i < N; ++i)
          if (!chosen[i]) out[i] = tree.nearest(xb + 3 * i);
      }
    }
  });
  if (stats) {
    for (const auto& s : per) {
      stats->bids += s.bids;
      stats->fallback_searches += s.fallback_searches;
      stats->greedy_repaired += s.greedy_repaired;
      stats->phases = std::max(stats->phases, s.phases);
      stats->exact_rounds = std::max(stats->exact_rounds, s.exact_rounds);
      stats->lower_bound += s.lower_bound;
      add_phase_log(stats->phase_log, s.phase_log);
    }
    stats->seconds += since(t0);
  }
  return phi.to(x.device());
}

}  // namespace

torch::Tensor emd_assignment(const torch::Tensor& x, const torch::Tensor& y, const EmdOptions& o, EmdStats* stats) {
  Method m;
  if (o.method == "auction")
    m = Method::Auction;
  else if (o.method == "msn")
    m = Method::Msn;
  else if (o.method == "exact")
    m = Method::Exact;
  else
    SPA_THROW("emd_assignment: method must be auction, msn or exact, got \"{}\"", o.method);
  return solve_batch(x, y, m, o, stats);
}

torch::Tensor auction_msn(const torch::Tensor& x, const torch::Tensor& y, double eps, int iterations, EmdStats* stats) {
  EmdOptions o;
  o.method = "msn";
  o.msn_eps = eps;
  o.msn_iterations = iterations;
  return emd_assignment(x, y, o, stats);
}

torch::Tensor exact_assignment(const torch::Tensor& x, const torch::Tensor& y, const std::string& cost,
                               EmdStats* stats) {
  EmdOptions o;
  o.method = "exact";
  o.cost = cost;
  return emd_assignment(x, y, o, stats);
}

torch::Tensor distinct_fraction(const torch::Tensor& phi, int64_t num_targets) {
  SPA_CHECK(phi.dim() == 2, "distinct_fraction: phi must be [B,N], got {}", c10::str(phi.sizes()));
  auto p = phi.to(torch::kCPU, torch::kInt64).contiguous();
  const int64_t B = p.size(0), N = p.size(1);
  auto out = torch::empty({B}, torch::kFloat64);
  for (int64_t b = 0; b < B; ++b) {
    std::vector<char> seen(std::max<int64_t>(num_targets, 1), 0);
    int64_t distinct = 0;
    const int64_t* row = p[b].data_ptr<int64_t>();
    for (int64_t i = 0; i < N; ++i) {
      SPA_CHECK(row[i] >= 0 && row[i] < num_targets, "distinct_fraction: target {} out of range [0, {})", row[i],
                num_targets);
      if (!seen[row[i]]) {
        seen[row[i]] = 1;
        ++distinct;
      }
    }
    out[b] = N ? static_cast<double>(distinct) / static_cast<double>(N) : 1.0;
  }
  return out;
}

}  // namespace spa::geometry
