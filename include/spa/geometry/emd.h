// Earth mover's distance assignment between two point sets (docs/METHOD.md sections 4 and 13):
// a bijection phi with x[i] matched to y[phi[i]] that (nearly) minimises the mean distance.
//
// Three solvers behind one front end:
// - "auction" (ours, default): Bertsekas' forward auction with epsilon scaling and Gauss-Seidel
//   bidding. Each bid needs the best and second-best object of min(c_ij + p_j). A bidder keeps a
//   list (its K nearest objects, grown by what searches find) and a floor: a lower bound on the
//   reduced cost of every object outside the list, valid for good because prices only rise. The
//   list answers when its second best is within certificate_slack x eps of the floor; otherwise
//   a branch-and-bound search over a KD-tree whose nodes keep their lowest price
//   (priced_kd_tree.h) refreshes the floor and adds the objects that beat the list. Every person
//   ends (1 + certificate_slack) eps-happy, so the mean cost is at most the optimum +
//   (1 + certificate_slack) x eps_final x the mean nearest-neighbour cost, which is at most the
//   optimum itself: 1 % with the defaults. A new phase keeps the pairs still eps-happy at the
//   smaller eps. A bid budget guards the worst case; leftovers are then matched greedily, so the
//   result is always a bijection.
// - "msn": a port of MSN's CUDA auction (the authors' reference): fixed eps (0.002), Jacobi
//   rounds (50), bid value 3 - |x - y| - price, highest increment wins and evicts; in the last
//   round every unassigned bidder takes its object without eviction, so targets repeat.
// - "exact": LEMON network simplex (min-cost perfect matching), on the K-NN graph plus a
//   feasible matching, with arcs of negative reduced cost added until none is left (so the
//   answer is the optimum of the full dense problem). For tests and small-N benchmarks.
//
// Unequal sizes (N != M): the larger set is subsampled to the smaller size with a seeded random
// permutation (std::mt19937_64(seed + b), first min(N,M) indices), the subsets are matched, and
// when N > M the x points left out take their nearest y (so phi is [B,N] and never fails).
// Letters: B batch, N points of x, M points of y.
#pragma once
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace spa::geometry {

struct EmdOptions {
  std::string method = "auction";  // auction | msn | exact
  std::string cost = "euclidean";  // euclidean | squared: what the assignment minimises
  // auction: eps scaled from eps_start to eps_final, both relative to the mean nearest-neighbour
  // cost; mean cost <= optimum + (1 + certificate_slack) eps_final (each a fraction of that
  // scale, which is at most the optimal mean cost: 1 % of the optimum with the defaults).
  double eps_start = 1.0;
  double eps_final = 0.001;
  double eps_factor = 6.0;        // eps divided by this between phases
  int candidates = 16;            // K nearest neighbours cached per bidder
  double certificate_slack = 9;   // x eps: how far a list's second best may exceed its floor
  int list_growth = 32;           // room per list for the objects searches add
  double max_bids_per_point = 400;  // per phase; beyond it leftovers are matched greedily
  bool keep_happy = true;           // a new phase keeps the pairs still eps-happy (else: full reset)
  // msn: the authors' settings (eps 0.002 at training time, 50 iterations).
  double msn_eps = 0.002;
  int msn_iterations = 50;
  uint64_t seed = 0;  // subsampling of unequal sizes
  // auction: also compute the dual lower bound on the optimal mean cost from the final prices
  // (sum_i min_j (c_ij + p_j) - sum_j p_j) / n, one exact search per point.
  bool dual_bound = false;
};

// One eps phase of our auction (EmdStats::phase_log). Like the other counters, the log adds up
// over batch items and over calls that share an EmdStats, by phase index.
struct EmdPhase {
  double eps = 0;            // this phase's eps, relative to the mean nearest-neighbour cost
  int64_t started = 0;       // persons re-auctioned (not kept from the previous phase)
  int64_t bids = 0;
  int64_t tail_bids = 0;     // bids made while at most 0.5 % of the persons were unassigned
  int64_t searches = 0;      // bids that needed a KD-tree search
  double seconds = 0;
};

struct EmdStats {
  double seconds = 0;
  int64_t bids = 0;               // auction / msn bids over the batch
  int64_t fallback_searches = 0;  // bids that needed a KD-tree search (the list was not certified)
  int64_t greedy_repaired = 0;    // points matched by the leftover pass (0 when the auction finished)
  int phases = 0;
  int exact_rounds = 0;           // exact: network simplex solves (arc generation rounds)
  double lower_bound = 0;         // auction with dual_bound: sum over batch items of the bound on the optimal mean cost
  std::vector<EmdPhase> phase_log;  // auction: where the bids go, phase by phase
};

// x [B,N,3], y [B,M,3] (any floating dtype / device; solved on the CPU in float32, batch items in
// parallel) -> phi [B,N] int64 on x's device, x[b,i] matched to y[b,phi[b,i]]. No gradient.
torch::Tensor emd_assignment(const torch::Tensor& x, const torch::Tensor& y, const EmdOptions& options = {},
                             EmdStats* stats = nullptr);

// The MSN reference and the exact solver as direct calls (same shapes and subsampling rule).
torch::Tensor auction_msn(const torch::Tensor& x, const torch::Tensor& y, double eps = 0.002, int iterations = 50,
                          EmdStats* stats = nullptr);
torch::Tensor exact_assignment(const torch::Tensor& x, const torch::Tensor& y, const std::string& cost = "euclidean",
                               EmdStats* stats = nullptr);

// Fraction of distinct targets in each row of phi [B,N] -> [B] float64 (1 = a bijection).
torch::Tensor distinct_fraction(const torch::Tensor& phi, int64_t num_targets);

// Single-set solvers on raw row-major float [n,3] buffers (equal sizes), for the benchmark.
namespace detail {
std::vector<int32_t> auction_assign(const float* x, const float* y, int64_t n, const EmdOptions& o, EmdStats* s);
std::vector<int32_t> msn_assign(const float* x, const float* y, int64_t n, double eps, int iterations, EmdStats* s);
std::vector<int32_t> exact_assign(const float* x, const float* y, int64_t n, bool squared, EmdStats* s);
}  // namespace detail

}  // namespace spa::geometry
