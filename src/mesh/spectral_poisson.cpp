#include "spa/mesh/spectral_poisson.h"

#include <ATen/Parallel.h>
#include <fftw3.h>

#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

#include "spa/core/error.h"
#include "spa/core/stopwatch.h"
#include "spa/geometry/knn.h"

namespace spa::mesh {
namespace {

// FFTW plans for in-place 3-D real transforms, cached by size: planning costs tens of ms and a
// posed body keeps hitting the same few FFT-friendly sizes from frame to frame.
struct Plans {
  fftwf_plan forward = nullptr, inverse = nullptr;
};

std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

Plans get_plans(int nx, int ny, int nz, int threads, float* buffer) {
  static std::map<std::tuple<int, int, int, int>, Plans> cache;
  std::lock_guard<std::mutex> lock(planner_mutex());
  static bool init = [] {
    fftwf_init_threads();
    return true;
  }();
  (void)init;
  const auto key = std::make_tuple(nx, ny, nz, threads);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (cache.size() >= 32) {  // bound the cache; plans are small but not free
    for (auto& kv : cache) {
      fftwf_destroy_plan(kv.second.forward);
      fftwf_destroy_plan(kv.second.inverse);
    }
    cache.clear();
  }
  fftwf_plan_with_nthreads(threads);
  auto* spec = reinterpret_cast<fftwf_complex*>(buffer);
  // FFTW_ESTIMATE leaves the buffer untouched during planning.
  Plans p;
  p.forward = fftwf_plan_dft_r2c_3d(nx, ny, nz, buffer, spec, FFTW_ESTIMATE);
  p.inverse = fftwf_plan_dft_c2r_3d(nx, ny, nz, spec, buffer, FFTW_ESTIMATE);
  SPA_CHECK(p.forward && p.inverse, "spectral Poisson: FFTW could not plan a {}x{}x{} transform", nx, ny, nz);
  cache[key] = p;
  return p;
}

// Trilinear weights of continuous grid coordinate u: base index and fractions.
inline void cell_of(double u, int* i0, float* t) {
  const double f = std::floor(u);
  *i0 = static_cast<int>(f);
  *t = static_cast<float>(u - f);
}

}  // namespace

int fft_friendly_size(int want) {
  for (int n = std::max(2, want);; ++n) {
    if (n % 2) continue;
    int m = n;
    for (int p : {2, 3, 5, 7})
      while (m % p == 0) m /= p;
    if (m == 1) return n;
  }
}

double mean_point_spacing(const MatX3f& points, int max_queries) {
  const geometry::KdTree tree(points);
  const int64_t n = points.rows();
  const int64_t q = std::min<int64_t>(n, max_queries);
  double sum = 0;
  int64_t used = 0;
  for (int64_t s = 0; s < q; ++s) {
    const int64_t i = s * n / q;
    int64_t idx[2];
    float d2[2];
    tree.knn(points.row(i).data(), 2, idx, d2);
    sum += std::sqrt(static_cast<double>(d2[1]));
    ++used;
  }
  return used ? sum / used : 0;
}

std::pair<double, double> spectral_voxel_and_spacing(const MatX3f& points, const SpectralOptions& opt) {
  const double L = (points.colwise().maxCoeff() - points.colwise().minCoeff()).cast<double>().maxCoeff();
  const double measured = opt.spacing > 0 ? opt.spacing : mean_point_spacing(points);
  const double spacing = measured > 0 ? measured : L / std::sqrt(double(points.rows()));
  // Voxel: fine enough for thin parts (fingers ~1.5 cm), at most 448 cells along the box; auto
  // ties it to the point spacing. Sparse points (spacing > voxel) get their detail back from the
  // vertex projection (mesher.cpp), so the Gaussian stays narrow and only a very coarse grid
  // (the L/96 cap) widens it to bridge the gaps (BENCHMARKS "mesh" has the sweeps).
  double h = opt.voxel_size;
  if (h <= 0 && opt.resolution > 0) h = L / opt.resolution;
  if (h <= 0) h = std::clamp(0.6 * spacing, L / 448.0, L / 96.0);
  return {h, measured};
}

SpectralField spectral_poisson_field(const MatX3f& points, const MatX3f& normals, const SpectralOptions& opt) {
  SpectralField out;
  const int64_t N = points.rows();
  double t0 = now_s();
  Eigen::Vector3d lo = points.colwise().minCoeff().cast<double>().transpose();
  Eigen::Vector3d hi = points.colwise().maxCoeff().cast<double>().transpose();
  const Eigen::Vector3d ext = hi - lo;
  const double L = ext.maxCoeff();
  const auto [h, measured] = spectral_voxel_and_spacing(points, opt);
  out.spacing = measured;
  const double spacing = out.spacing > 0 ? out.spacing : L / std::sqrt(double(N));
  double sigma = opt.sigma_voxels;
  if (sigma < 0) sigma = std::clamp(0.3 * spacing / h, 0.5, 3.0);
  out.sigma_voxels = sigma;
  const int pad = opt.padding > 0 ? opt.padding : static_cast<int>(std::ceil(3 * sigma)) + 4;
  std::array<int, 3> dims;
  Eigen::Vector3d origin;
  for (int d = 0; d < 3; ++d) {
    dims[d] = fft_friendly_size(static_cast<int>(std::ceil(ext[d] / h)) + 1 + 2 * pad);
    origin[d] = 0.5 * (lo[d] + hi[d]) - 0.5 * h * (dims[d] - 1);
  }
  const int nx = dims[0], ny = dims[1], nz = dims[2];
  SPA_CHECK(int64_t(nx) * ny * nz <= (int64_t(1) << 31),
            "spectral Poisson: grid {}x{}x{} is too large (voxel {} m over a {} m box); raise voxel_size", nx, ny,
            nz, h, L);
  const int nzc = nz / 2 + 1, nzp = 2 * nzc;
  const int64_t stride_j = nzp, stride_i = int64_t(ny) * nzp;
  const size_t total = size_t(nx) * ny * nzp;
  out.bytes = total * sizeof(float);
  float* grid = fftwf_alloc_real(total);
  SPA_CHECK(grid != nullptr, "spectral Poisson: cannot allocate {} MB for the grid", out.bytes >> 20);
  out.storage = std::shared_ptr<float>(grid, [](float* p) { fftwf_free(p); });
  // Zeroing touches every page of a fresh buffer for the first time (hundreds of MB on a body with
  // a skirt): page faults dominate the splat, so spread them over the threads.
  at::parallel_for(0, static_cast<int64_t>(total), int64_t(1) << 22,
                   [&](int64_t b, int64_t e) { std::fill(grid + b, grid + e, 0.f); });

  // Per-point weights: area represented by each point / h^3, so the normal field is a surface
  // density. With density_weights, the area comes from a coarse count grid (uneven sampling:
  // posed avatars bunch points in folds and thin them on stretched skin).
  std::vector<float> w(N, static_cast<float>(spacing * spacing / (h * h * h)));
  if (opt.density_weights) {
    const double c = std::max(3 * spacing, 2 * h);
    std::array<int, 3> cd;
    for (int d = 0; d < 3; ++d) cd[d] = static_cast<int>(std::ceil(ext[d] / c)) + 3;
    std::vector<float> cnt(size_t(cd[0]) * cd[1] * cd[2], 0.f);
    auto cidx = [&](int i, int j, int k) { return (size_t(i) * cd[1] + j) * cd[2] + k; };
    std::vector<std::array<int, 3>> base(N);
    std::vector<std::array<float, 3>> frac(N);
    for (int64_t p = 0; p < N; ++p) {
      for (int d = 0; d < 3; ++d) cell_of((points(p, d) - lo[d]) / c + 1.0, &base[p][d], &frac[p][d]);
      for (int a = 0; a < 8; ++a) {
        const float wt = ((a & 1) ? frac[p][0] : 1 - frac[p][0]) * ((a & 2) ? frac[p][1] : 1 - frac[p][1]) *
                         ((a & 4) ? frac[p][2] : 1 - frac[p][2]);
        cnt[cidx(base[p][0] + (a & 1), base[p][1] + ((a >> 1) & 1), base[p][2] + ((a >> 2) & 1))] += wt;
      }
    }
    std::vector<float> dens(N);
    double mean = 0;
    for (int64_t p = 0; p < N; ++p) {
      float s = 0;
      for (int a = 0; a < 8; ++a) {
        const float wt = ((a & 1) ? frac[p][0] : 1 - frac[p][0]) * ((a & 2) ? frac[p][1] : 1 - frac[p][1]) *
                         ((a & 4) ? frac[p][2] : 1 - frac[p][2]);
        s += wt * cnt[cidx(base[p][0] + (a & 1), base[p][1] + ((a >> 1) & 1), base[p][2] + ((a >> 2) & 1))];
      }
      dens[p] = s;
      mean += s;
    }
    mean /= double(N);
    for (int64_t p = 0; p < N; ++p)
      w[p] *= static_cast<float>(std::clamp(mean / std::max<double>(dens[p], 1e-6), 0.25, 4.0));
  }

  // Splat the divergence of the staggered normal field directly: component d of point p lands
  // trilinearly on faces at (i + 1/2) e_d, and a face value v adds +v/h to the node below it and
  // -v/h to the node above it (the discrete divergence at nodes).
  for (int64_t p = 0; p < N; ++p) {
    Eigen::Vector3f n = normals.row(p);
    n /= n.norm();
    double u[3];
    for (int d = 0; d < 3; ++d) u[d] = (points(p, d) - origin[d]) / h;
    for (int d = 0; d < 3; ++d) {
      int b[3];
      float t[3];
      for (int e = 0; e < 3; ++e) cell_of(e == d ? u[e] - 0.5 : u[e], &b[e], &t[e]);
      const float v = w[p] * n[d] / static_cast<float>(h);
      const int64_t step = d == 0 ? stride_i : d == 1 ? stride_j : 1;
      for (int a = 0; a < 8; ++a) {
        const float wt = ((a & 1) ? t[0] : 1 - t[0]) * ((a & 2) ? t[1] : 1 - t[1]) * ((a & 4) ? t[2] : 1 - t[2]);
        const int64_t q = (b[0] + (a & 1)) * stride_i + (b[1] + ((a >> 1) & 1)) * stride_j + b[2] + ((a >> 2) & 1);
        grid[q] += v * wt;
        grid[q + step] -= v * wt;
      }
    }
  }
  double t1 = now_s();
  out.splat_s = t1 - t0;

  const int threads = std::max(1, at::get_num_threads());
  const Plans plans = get_plans(nx, ny, nz, threads, grid);
  auto* spec = reinterpret_cast<fftwf_complex*>(grid);
  fftwf_execute_dft_r2c(plans.forward, grid, spec);
  double t2 = now_s();

  // Solve in frequency space: Phi = G * D / lambda, with lambda the 7-point Laplacian's
  // eigenvalues and G SAP's spectral Gaussian (std sigma voxels in space); DC set to 0.
  std::vector<double> lam[3], gau[3];
  for (int d = 0; d < 3; ++d) {
    const int n = dims[d], m = d == 2 ? nzc : n;
    lam[d].resize(m);
    gau[d].resize(m);
    for (int k = 0; k < m; ++k) {
      const double s = std::sin(M_PI * k / n);
      lam[d][k] = -4.0 * s * s / (h * h);
      const double f = double(k <= n / 2 ? k : k - n) / n;  // cycles per voxel
      gau[d][k] = std::exp(-2.0 * M_PI * M_PI * sigma * sigma * f * f);
    }
  }
  const double norm = 1.0 / (double(nx) * ny * nz);
  at::parallel_for(0, nx, 1, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i)
      for (int j = 0; j < ny; ++j) {
        fftwf_complex* row = spec + (i * ny + j) * nzc;
        for (int k = 0; k < nzc; ++k) {
          const double l = lam[0][i] + lam[1][j] + lam[2][k];
          const double f = l < 0 ? gau[0][i] * gau[1][j] * gau[2][k] * norm / l : 0.0;
          row[k][0] = static_cast<float>(row[k][0] * f);
          row[k][1] = static_cast<float>(row[k][1] * f);
        }
      }
  });
  double t3 = now_s();
  fftwf_execute_dft_c2r(plans.inverse, spec, grid);
  double t4 = now_s();
  out.fft_s = (t2 - t1) + (t4 - t3);

  out.view.data = grid;
  out.view.dims = dims;
  out.view.stride_i = stride_i;
  out.view.stride_j = stride_j;
  out.view.origin = {origin[0], origin[1], origin[2]};
  out.view.h = h;

  // Iso value: mean field at the input points (Kazhdan et al. 2006).
  double sum = 0;
  for (int64_t p = 0; p < N; ++p) {
    int b[3];
    float t[3];
    for (int d = 0; d < 3; ++d) cell_of((points(p, d) - origin[d]) / h, &b[d], &t[d]);
    float s = 0;
    for (int a = 0; a < 8; ++a) {
      const float wt = ((a & 1) ? t[0] : 1 - t[0]) * ((a & 2) ? t[1] : 1 - t[1]) * ((a & 4) ? t[2] : 1 - t[2]);
      s += wt * grid[(b[0] + (a & 1)) * stride_i + (b[1] + ((a >> 1) & 1)) * stride_j + b[2] + ((a >> 2) & 1)];
    }
    sum += s;
  }
  out.iso = static_cast<float>(sum / double(N));
  out.solve_s = (t3 - t2) + (now_s() - t4);
  return out;
}

}  // namespace spa::mesh
