// Spectral Poisson indicator field from oriented points, after Shape As Points (Peng et al. 2021;
// docs/METHOD.md section 13), reworked for CPUs:
//  - the grid is fitted tightly to the points with cubic voxels and FFT-friendly sizes (a standing
//    body fills ~1/8 of its bounding cube, so this is ~5x fewer cells than SAP's r^3 cube);
//  - normals are splatted trilinearly onto a staggered (MAC) grid and the divergence is taken in
//    space, so one real FFT forward and one inverse suffice (SAP: three forward, one inverse);
//  - the solve uses the eigenvalues of the discrete 7-point Laplacian, which is exactly
//    div o grad of the staggered differences, times SAP's spectral Gaussian.
// The field is ~ -1 inside, ~0 outside (outward normals); its level set at the mean value at the
// input points is the surface (Kazhdan et al. 2006).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <utility>

#include "spa/core/types.h"
#include "spa/mesh/marching_cubes.h"

namespace spa::mesh {

struct SpectralOptions {
  double voxel_size = 0;       // metres; 0 = from resolution / spacing
  int resolution = 0;          // cells along the longest side of the point box; 0 = auto
  double sigma_voxels = -1;    // spatial std of the spectral Gaussian in voxels; < 0 = auto
  int padding = 0;             // empty cells on each side (periodic grid); 0 = auto
  bool density_weights = true; // scale each normal by the area it represents (uneven sampling)
  double spacing = 0;          // mean point spacing if already known (metres); 0 = estimate
};

// The voxel size (metres) and the point spacing spectral_poisson_field uses for these points.
std::pair<double, double> spectral_voxel_and_spacing(const MatX3f& points, const SpectralOptions& options);

struct SpectralField {
  std::shared_ptr<float> storage;     // FFTW-aligned, in-place layout (last dim padded)
  GridView view;                      // nodes, strides, origin, voxel size
  float iso = 0;                      // mean field value at the input points
  double spacing = 0;                 // estimated mean point spacing (metres)
  double sigma_voxels = 0;            // Gaussian used
  size_t bytes = 0;                   // grid memory
  double splat_s = 0, fft_s = 0, solve_s = 0;  // stage times
};

// points [N,3], normals [N,3] (validated by the caller, reconstruct_surface).
SpectralField spectral_poisson_field(const MatX3f& points, const MatX3f& normals, const SpectralOptions& options);

// Smallest n >= want that is even and has only the prime factors 2, 3, 5, 7 (fast FFT sizes).
int fft_friendly_size(int want);

// Mean distance from a point to its nearest neighbour, on a deterministic subsample.
double mean_point_spacing(const MatX3f& points, int max_queries = 2000);

}  // namespace spa::mesh
