// spa bench kernels: the training kernels against their references, in one process.
// KNN and Chamfer vs brute force, EMD (ours vs the MSN auction port vs exact), and one DeltaNet /
// LBSNet training step with the tuned allocator vs glibc's fixed default thresholds.
#include <malloc.h>
#include <torch/optim/adam.h>

#include <torch/optim.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <random>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/core/log.h"
#include "spa/core/runtime.h"
#include "spa/geometry/emd.h"
#include "spa/geometry/emd_json.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/open_boundary.h"
#include "spa/losses/chamfer.h"
#include "spa/losses/emd_loss.h"
#include "spa/nn/delta_net.h"
#include "spa/nn/lbs_net.h"

namespace spa::bench {

namespace {

const std::vector<int> kSmplxParents = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                                        17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                                        37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};

// A body-like surface, 1 unit tall (MSN assumes [0,1]^3): ellipsoids for head, torso, arms and
// legs, sampled area-weighted (approximately, by the ellipsoid's surface-area proxy).
torch::Tensor body_cloud(int64_t n, uint64_t seed, double jitter) {
  struct E {
    double cx, cy, cz, rx, ry, rz;
  };
  const std::vector<E> parts = {{0.5, 0.90, 0.5, 0.06, 0.08, 0.07},  {0.5, 0.64, 0.5, 0.13, 0.18, 0.08},
                                {0.33, 0.66, 0.5, 0.035, 0.15, 0.035}, {0.67, 0.66, 0.5, 0.035, 0.15, 0.035},
                                {0.44, 0.25, 0.5, 0.05, 0.23, 0.05},  {0.56, 0.25, 0.5, 0.05, 0.23, 0.05}};
  std::vector<double> area;
  for (const auto& e : parts)
    area.push_back(std::pow((std::pow(e.rx * e.ry, 1.6) + std::pow(e.rx * e.rz, 1.6) + std::pow(e.ry * e.rz, 1.6)) / 3,
                            1 / 1.6));
  std::mt19937_64 rng(seed);
  std::discrete_distribution<int> pick(area.begin(), area.end());
  std::normal_distribution<double> g(0, 1);
  auto out = torch::empty({1, n, 3});
  auto a = out.accessor<float, 3>();
  for (int64_t i = 0; i < n; ++i) {
    const auto& e = parts[pick(rng)];
    double u = g(rng), v = g(rng), w = g(rng), r = std::sqrt(u * u + v * v + w * w) + 1e-12;
    a[0][i][0] = static_cast<float>(e.cx + e.rx * u / r + jitter * g(rng));
    a[0][i][1] = static_cast<float>(e.cy + e.ry * v / r + jitter * g(rng));
    a[0][i][2] = static_cast<float>(e.cz + e.rz * w / r + jitter * g(rng));
  }
  return out;
}

std::string f3(double v) { return fmt::format("{:.3f}", v); }
std::string f4(double v) { return fmt::format("{:.4f}", v); }
std::string secs(double v) { return v < 0.01 ? fmt::format("{:.2f} ms", v * 1e3) : fmt::format("{:.3f} s", v); }

double mean_dist(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& phi) {
  return losses::emd_loss(x, y, phi, {false, {}}).mean().item<double>();
}

// 1-NN of every query by brute force (chunked cdist): the reference for the KD-tree.
torch::Tensor brute_nn(const torch::Tensor& q, const torch::Tensor& r) {
  std::vector<torch::Tensor> parts;
  for (int64_t s = 0; s < q.size(1); s += 1024) {
    auto d = torch::cdist(q.narrow(1, s, std::min<int64_t>(1024, q.size(1) - s)), r);
    parts.push_back(std::get<1>(d.min(2)));
  }
  return torch::cat(parts, 1);
}

void set_glibc_defaults(bool tuned) {
  if (tuned) {
    configure_allocator();
  } else {
    // glibc's default values, fixed (explicit mallopt disables the dynamic mmap threshold).
    mallopt(M_MMAP_THRESHOLD, 128 * 1024);
    mallopt(M_TRIM_THRESHOLD, 128 * 1024);
  }
}

template <class Net, class Fwd>
Timing train_step_timing(Net& net, Fwd fwd, int reps) {
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(5e-4));
  return time_it(
      [&] {
        opt.zero_grad();
        auto loss = fwd();
        loss.backward();
        opt.step();
      },
      reps);
}

}  // namespace

int bench_kernels(const Args& args) {
  CLI::App app{"spa bench kernels: KNN, Chamfer, EMD and network steps against their references"};
  bool quick = false, skip_nets = false;
  int threads = 0;
  int64_t n = 51200, n_small = 2048;
  app.add_flag("--quick", quick, "Fewer repetitions; no 1-thread runs; network steps at 8,192 points only");
  app.add_flag("--skip-nets", skip_nets, "Skip the network training steps");
  app.add_option("--points", n, "Points per set for KNN / Chamfer / EMD")->capture_default_str();
  app.add_option("--exact-points", n_small, "Set size for the exact EMD comparison")->capture_default_str();
  app.add_option("--threads", threads, "LibTorch threads (0 = all cores)");
  std::string emd_json = "{}";
  bool emd_only = false;
  app.add_option("--emd", emd_json, "Our auction's settings as JSON, e.g. '{\"eps_final\":0.01}' (geometry/emd.h)")
      ->capture_default_str();
  app.add_flag("--emd-only", emd_only, "Only the EMD rows (solver design sweeps)");
  bool skip_emd = false;
  app.add_flag("--skip-emd", skip_emd, "Skip the EMD rows (e.g. the network steps at 51,200 points alone)");
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  configure_runtime({threads});
  Json emd_cfg;
  try {
    emd_cfg = Json::parse(emd_json);
  } catch (const std::exception& e) {
    SPA_THROW("bench kernels: --emd is not valid JSON ({}): {}", emd_json, e.what());
  }
  const geometry::EmdOptions ours_opts = geometry::emd_options_from_json(emd_cfg);
  const int reps = quick ? 3 : 7;
  std::printf("spa bench kernels%s (N = %ld)\nmachine: %s\n\n", quick ? " --quick" : "", static_cast<long>(n),
              machine_line().c_str());
  Table table({"kernel", "size", "ours", "reference", "ratio (ref / ours)", "notes"});
  table.stream_to(stderr);  // rows as they are measured; the markdown table at the end

  auto x = body_cloud(n, 1, 0.004);  // "prediction": independent sample, 4 mm jitter at 1 unit height
  auto y = body_cloud(n, 2, 0.0);    // "scan"

  // --- KNN: KD-tree 1-NN both ways (2 builds + queries) vs brute force on a query subsample.
  if (!emd_only) {
    auto t = time_it(
        [&] {
          geometry::knn_indices(x, y, 1);
          geometry::knn_indices(y, x, 1);
        },
        reps);
    const int64_t sub = std::min<int64_t>(n, 2048);
    torch::Tensor bf;
    auto tb = time_it([&] { bf = brute_nn(x.narrow(1, 0, sub), y); }, 1, false);
    const double brute = tb.median_s * 2.0 * static_cast<double>(n) / static_cast<double>(sub);
    auto ours = geometry::knn_indices(x.narrow(1, 0, sub), y, 1).squeeze(-1);
    const double agree = ours.eq(bf).to(torch::kFloat64).mean().item<double>();
    table.add({"KNN 1-NN, both directions", fmt::format("{} x {}", n, n), secs(t.median_s), secs(brute),
               fmt::format("{:.0f}x", brute / t.median_s),
               fmt::format("brute force timed on {} queries, scaled to 2 x {}; same index {:.4f}", sub, n, agree)});
    auto t16 = time_it([&] { geometry::knn_indices(x, y, 16); }, reps);
    table.add({"KNN 16-NN, one direction", fmt::format("{} x {}", n, n), secs(t16.median_s), "-", "-", "tree build + queries"});
  }
  // --- Chamfer: forward + backward at N; value vs brute force at 8,192 (both timed).
  if (!emd_only) {
    auto xg = x.clone().requires_grad_(true);
    auto t = time_it(
        [&] {
          auto l = losses::chamfer_distance(xg, y).sum();
          l.backward();
        },
        reps);
    const int64_t m = std::min<int64_t>(n, 8192);
    auto xs = x.narrow(1, 0, m), ys = y.narrow(1, 0, m);
    double ours_v = 0, ref_v = 0;
    auto to = time_it([&] { ours_v = losses::chamfer_distance(xs, ys).item<double>(); }, reps);
    auto tr = time_it([&] { ref_v = losses::chamfer_distance_brute_force(xs, ys).item<double>(); }, 1);
    table.add({"Chamfer fwd+bwd", fmt::format("{} x {}", n, n), secs(t.median_s), "-", "-", "KD-tree + gathered loss"});
    table.add({"Chamfer fwd", fmt::format("{} x {}", m, m), secs(to.median_s), secs(tr.median_s),
               fmt::format("{:.0f}x", tr.median_s / to.median_s),
               fmt::format("brute force (chunked bmm); relative difference {:.1e}", std::abs(ours_v - ref_v) / ref_v)});
  }
  // --- EMD at the small size: ours vs MSN port vs exact (LEMON).
  if (!skip_emd) {
    auto xs = body_cloud(n_small, 3, 0.004), ys = body_cloud(n_small, 4, 0.0);
    torch::Tensor pe, po, pm;
    geometry::EmdStats se;
    auto te = time_it([&] { pe = geometry::exact_assignment(xs, ys, "euclidean", &se); }, 1, false);
    const double exact = mean_dist(xs, ys, pe);
    auto to = time_it([&] { po = geometry::emd_assignment(xs, ys, ours_opts); }, reps);
    auto tm = time_it([&] { pm = geometry::auction_msn(xs, ys, 0.002, 50); }, reps);
    auto row = [&](const std::string& name, const torch::Tensor& phi, const Timing& tt) {
      table.add({name, fmt::format("{} x {}", n_small, n_small), secs(tt.median_s), secs(te.median_s),
                 fmt::format("{:.1f}x", te.median_s / tt.median_s),
                 fmt::format("distinct {:.2f} %, mean distance / exact {}",
                             100 * geometry::distinct_fraction(phi, n_small).item<double>(), f4(mean_dist(xs, ys, phi) / exact))});
    };
    row("EMD ours (auction, eps scaling)", po, to);
    row("EMD MSN port (eps 0.002, 50 it.)", pm, tm);
    table.add({"EMD exact (LEMON network simplex)", fmt::format("{} x {}", n_small, n_small), secs(te.median_s), "-", "-",
               fmt::format("mean distance {:.5f}, {} arc-generation rounds", exact, se.exact_rounds)});
  }
  // --- EMD at N: ours vs MSN port, ours certified by its dual lower bound.
  if (!skip_emd) {
    torch::Tensor po, pm;
    geometry::EmdStats so, sm;
    geometry::EmdOptions o = ours_opts;
    auto to = time_it([&] { po = geometry::emd_assignment(x, y, o, &so); }, reps);
    o.dual_bound = true;
    geometry::EmdStats sb;
    geometry::emd_assignment(x, y, o, &sb);
    auto tm = time_it([&] { pm = geometry::auction_msn(x, y, 0.002, 50, &sm); }, quick ? 1 : 3);
    const double ours = mean_dist(x, y, po), msn = mean_dist(x, y, pm);
    table.add({"EMD ours (auction, eps scaling)", fmt::format("{} x {}", n, n), secs(to.median_s),
               secs(tm.median_s), fmt::format("{:.2f}x", tm.median_s / to.median_s),
               fmt::format("vs MSN port; distinct {:.2f} %, mean distance / dual lower bound {} (optimum lies between); "
                           "{} bids/call, {} KD-tree searches",
                           100 * geometry::distinct_fraction(po, n).item<double>(), f4(ours / sb.lower_bound),
                           so.bids / (reps + 1), so.fallback_searches / (reps + 1))});
    table.add({"EMD MSN port (eps 0.002, 50 it.)", fmt::format("{} x {}", n, n), secs(tm.median_s), "-", "-",
               fmt::format("distinct {:.2f} %, mean distance / ours' lower bound {} (biased low by repeats)",
                           100 * geometry::distinct_fraction(pm, n).item<double>(), f4(msn / sb.lower_bound))});
    // Where the bids go: one row per eps phase of a single call (the dual-bound run).
    const double per_pt = 1.0 / static_cast<double>(n);
    for (size_t k = 0; k < sb.phase_log.size(); ++k) {
      const geometry::EmdPhase& p = sb.phase_log[k];
      table.add({fmt::format("EMD ours, phase {} of {}", k + 1, sb.phase_log.size()), fmt::format("{} x {}", n, n),
                 secs(p.seconds), "-", "-",
                 fmt::format("eps {:.3g} x mean NN cost; {} persons re-auctioned; {:.2f} bids/point, {:.0f} % of "
                             "them while <= 0.5 % were unassigned; {:.2f} searches/point",
                             p.eps, p.started, p.bids * per_pt, p.bids ? 100.0 * p.tail_bids / p.bids : 0.0,
                             p.searches * per_pt)});
    }
    // batch of 8 frames (the (ref) batch), items in parallel
    auto xb = x.expand({8, n, 3}).contiguous(), yb = y.expand({8, n, 3}).contiguous();
    auto tb = time_it([&] { geometry::emd_assignment(xb, yb, ours_opts); }, 1);
    table.add({"EMD ours, batch 8", fmt::format("8 x {} x {}", n, n), secs(tb.median_s), "-", "-",
               fmt::format("{} per frame", secs(tb.median_s / 8))});
  }
  // --- EMD on a poorly matched pair, as a posed template early in training meets its target
  // scan: y is the same body widened by 15 % and shifted 3 cm. The reduced-cost landscape is
  // flat along the transport direction, so ours' bids search widely; this is why training
  // defaults to MSN's auction.
  if (!skip_emd) {
    const int64_t nm = 4096;
    auto xm = body_cloud(nm, 7, 0.0);
    auto ym = body_cloud(nm, 8, 0.0) * torch::tensor({1.15f, 1.0f, 1.15f}) + torch::tensor({0.03f, 0.0f, 0.0f});
    torch::Tensor po, pm;
    geometry::EmdStats so;
    auto to = time_it([&] { po = geometry::emd_assignment(xm, ym, ours_opts, &so); }, quick ? 1 : 3);
    auto tm = time_it([&] { pm = geometry::auction_msn(xm, ym, 0.002, 50); }, quick ? 1 : 3);
    table.add({"EMD ours, mismatched sets", fmt::format("{} x {}", nm, nm), secs(to.median_s), secs(tm.median_s),
               fmt::format("{:.3f}x", tm.median_s / to.median_s),
               fmt::format("vs MSN port; mean distance ours {} vs MSN {} (MSN distinct {:.1f} %); {} KD-tree searches",
                           f4(mean_dist(xm, ym, po)), f4(mean_dist(xm, ym, pm)),
                           100 * geometry::distinct_fraction(pm, nm).item<double>(), so.fallback_searches)});
  }
  // --- Scan holes (train's scan_holes): which posed points lie beyond an open scan's rim, per step
  // 2 x 9,258 queries at the cpu preset. A 40,000-face sphere of radius 0.5 with the cap below
  // y = -0.4 cut away (a sole cut at the floor); queries on the whole sphere with 4 mm jitter, so
  // the points over the cap should be flagged. Reference: exhaustive closest point over all faces.
  if (!emd_only) {
    const int rings = 100, segs = 200;
    const float R = 0.5f, cut = -0.4f;
    MatX3f V((rings - 1) * segs + 2, 3);
    V.row(0) << 0, R, 0;
    for (int i = 1; i < rings; ++i)
      for (int j = 0; j < segs; ++j) {
        const float th = 3.14159265f * static_cast<float>(i) / rings, ph = 6.2831853f * static_cast<float>(j) / segs;
        V.row(1 + (i - 1) * segs + j) << R * std::sin(th) * std::cos(ph), R * std::cos(th), R * std::sin(th) * std::sin(ph);
      }
    V.row(V.rows() - 1) << 0, -R, 0;
    std::vector<Eigen::Vector3i> fs;
    auto vid = [&](int i, int j) { return i == 0 ? 0 : i == rings ? static_cast<int>(V.rows() - 1) : 1 + (i - 1) * segs + (j % segs); };
    for (int i = 0; i < rings; ++i)
      for (int j = 0; j < segs; ++j) {
        const int a = vid(i, j), b = vid(i, j + 1), c = vid(i + 1, j), d = vid(i + 1, j + 1);
        if (i > 0) fs.emplace_back(a, b, c);
        if (i < rings - 1) fs.emplace_back(b, d, c);
      }
    std::vector<Eigen::Vector3i> kept;
    for (const auto& f : fs)
      if ((V(f[0], 1) + V(f[1], 1) + V(f[2], 1)) / 3 > cut) kept.push_back(f);
    MatX3i F(static_cast<int64_t>(kept.size()), 3);
    for (size_t k = 0; k < kept.size(); ++k) F.row(static_cast<int64_t>(k)) = kept[k].transpose();
    const int64_t nq = 2 * 9258;
    std::mt19937_64 rng(7);
    std::normal_distribution<float> g(0, 1);
    MatX3f Q(nq, 3);
    for (int64_t i = 0; i < nq; ++i) {
      Eigen::Vector3f u(g(rng), g(rng), g(rng));
      Q.row(i) = (R * u.normalized() + 0.004f * Eigen::Vector3f(g(rng), g(rng), g(rng))).transpose();
    }
    std::vector<char> flags;
    double build_s = 0;
    auto tb = time_it([&] { geometry::OpenBoundaryQuery q(V, F); }, 3);
    build_s = tb.median_s;
    const geometry::OpenBoundaryQuery q(V, F);
    auto t = time_it([&] { flags = q.beyond_boundary(Q, 0.002f); }, reps);
    const int64_t sub = 256;
    std::vector<float> brute(sub);
    auto tr = time_it([&] {
      for (int64_t i = 0; i < sub; ++i) {
        float best = 1e30f;
        for (int64_t f = 0; f < F.rows(); ++f)
          best = std::min(best, (geometry::closest_point_on_triangle(Q.row(i).transpose(), V.row(F(f, 0)).transpose(),
                                                                     V.row(F(f, 1)).transpose(), V.row(F(f, 2)).transpose()) -
                                 Q.row(i).transpose()).norm());
        brute[static_cast<size_t>(i)] = best;
      }
    }, 1, false);
    const geometry::ClosestPointQuery cq(V, F);
    float worst = 0;
    for (int64_t i = 0; i < sub; ++i) worst = std::max(worst, std::abs(cq.query(Q.row(i).transpose()).distance - brute[static_cast<size_t>(i)]));
    const double brute_s = tr.median_s * static_cast<double>(nq) / sub;
    int64_t flagged = 0, below = 0;
    for (int64_t i = 0; i < nq; ++i) flagged += flags[static_cast<size_t>(i)], below += Q(i, 1) < cut;
    table.add({"Scan holes: points beyond the rim", fmt::format("{} points, {} faces", nq, F.rows()), secs(t.median_s),
               secs(brute_s), fmt::format("{:.0f}x", brute_s / t.median_s),
               fmt::format("{} open edges; flagged {:.2f} % (points below the cut {:.2f} %); closest-point distance vs "
                           "brute force (timed on {} queries, scaled) max diff {:.1e} m; build {}",
                           q.open_edges(), 100.0 * flagged / nq, 100.0 * below / nq, sub, worst, secs(build_s))});
  }
  // --- Network training steps (fwd + bwd + Adam), tuned allocator vs glibc fixed defaults.
  if (!skip_nets && !emd_only) {
    const std::vector<int64_t> sizes = quick ? std::vector<int64_t>{8192} : std::vector<int64_t>{8192, n};
    for (int64_t pts : sizes) {
      auto xp = body_cloud(pts, 5, 0.0);
      auto cond = torch::randn({1, 73});
      nn::DeltaNet delta;
      nn::LbsNet lbs(nn::LbsNetOptions{}, kSmplxParents);
      auto target = torch::softmax(torch::randn({1, pts, 55}), -1);
      auto dfwd = [&] {
        auto o = delta->forward(xp, cond);
        return o.offset.pow(2).mean() + o.rotation.pow(2).mean();
      };
      auto lfwd = [&] { return (lbs->forward(xp) - target).pow(2).mean(); };
      const int r = pts > 10000 ? (quick ? 1 : 3) : reps;
      set_glibc_defaults(false);
      auto d_off = train_step_timing(delta, dfwd, r);
      auto l_off = train_step_timing(lbs, lfwd, r);
      set_glibc_defaults(true);
      auto d_on = train_step_timing(delta, dfwd, r);
      auto l_on = train_step_timing(lbs, lfwd, r);
      auto add = [&](const char* name, const Timing& on, const Timing& off) {
        table.add({name, fmt::format("{} points", pts), secs(on.median_s), secs(off.median_s),
                   fmt::format("{:.2f}x", off.median_s / on.median_s),
                   fmt::format("tuned mallopt vs glibc fixed default thresholds, {} threads", runtime_threads())});
      };
      add("DeltaNet step (8 x 512, fwd+bwd+Adam)", d_on, d_off);
      add("LBSNet step (5 x 128, fwd+bwd+Adam)", l_on, l_off);
      if (!quick && threads == 0 && runtime_threads() > 1) {
        const int t_all = runtime_threads();
        configure_runtime({1});
        auto d1 = train_step_timing(delta, dfwd, r);
        auto l1 = train_step_timing(lbs, lfwd, r);
        configure_runtime({t_all});
        table.add({"DeltaNet step, 1 thread", fmt::format("{} points", pts), secs(d_on.median_s), secs(d1.median_s),
                   fmt::format("{:.2f}x", d1.median_s / d_on.median_s), fmt::format("{} threads vs 1", t_all)});
        table.add({"LBSNet step, 1 thread", fmt::format("{} points", pts), secs(l_on.median_s), secs(l1.median_s),
                   fmt::format("{:.2f}x", l1.median_s / l_on.median_s), fmt::format("{} threads vs 1", t_all)});
      }
    }
  }
  table.print();
  return 0;
}

}  // namespace spa::bench
