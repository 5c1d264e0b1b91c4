// Oriented point sampling on triangle surfaces (docs/METHOD.md sections 4, 6, 9): the training losses
// compare the deformed avatar points with N points sampled from each target scan, and the
// surface metrics (eval, the mesh benchmarks) sample both meshes. The one area-weighted sampler
// of the library. Shapes: N samples, V vertices, F faces.
#pragma once
#include <cstdint>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::geometry {

struct SurfaceSamples {
  MatX3f points;        // [N,3] positions on the surface
  MatX3f normals;       // [N,3] unit face normals of the sampled faces
  MatX3f colors;        // [N,3] RGB in 0..1 (texture at the interpolated UV, else interpolated
                        // vertex colours); empty when the mesh has neither
  VecXi face_ids;       // [N] sampled face per point
  MatX3f barycentrics;  // [N,3] weights of the face's three corners (sum to 1)
  int64_t size() const { return points.rows(); }
};

// The random stream behind the draws. Each caller keeps the stream its recorded figures came
// from, so that a seed gives the same samples as before the samplers were merged (issue #20).
enum class SampleStream {
  Spa,         // spa::Rng (core/rng.h), stream 1; no std:: distributions, so the same on every
               // standard library. Training scans, data and synth.
  Mt64,        // std::mt19937_64 with 53-bit uniforms, positions in double: eval::compare_meshes and
               // (with double_areas) avatar::semantic_samples.
  Mt64StdReal  // std::mt19937_64 through std::uniform_real_distribution: geometry::compare_surfaces
               // (the mesh benchmarks) and synth::sample_mesh_surface.
};

struct SampleOptions {
  // Per face (F entries, each finite and >= 0): probability proportional to area x weight, for
  // denser samples where a region needs them (data::region_face_weights). Empty: area only.
  std::vector<float> face_weights;
  SampleStream stream = SampleStream::Spa;
  bool double_areas = false;  // face areas in double arithmetic instead of face_areas()' float
  SampleOptions() = default;
  SampleOptions(std::vector<float> weights) : face_weights(std::move(weights)) {}  // NOLINT: implicit on purpose
  SampleOptions(SampleStream s) : stream(s) {}                                      // NOLINT: implicit on purpose
};

// Area-weighted i.i.d. sampling: each point picks a face with probability proportional to its
// area (times its weight), then a uniform point inside it. Deterministic under `seed`. Throws on
// an empty mesh, non-finite vertices, zero total area or n < 0. Empty face weights give the
// same samples as no weights.
SurfaceSamples sample_surface(const Mesh& mesh, int64_t n, uint64_t seed, const SampleOptions& options = {});

struct EvenSamplingOptions {
  int oversample = 5;  // candidates per output point before elimination
};

// Even (blue-noise-like) sampling with exactly n points: Yuksel's weighted sample elimination
// ("Sample Elimination for Generating Poisson Disk Sample Sets", 2015) on oversample * n
// area-weighted candidates, removing the most crowded candidate until n remain.
SurfaceSamples sample_surface_even(const Mesh& mesh, int64_t n, uint64_t seed,
                                   const EvenSamplingOptions& options = {});

// Fills samples.points/normals/colors from face_ids and barycentrics (used by both samplers;
// public so that callers can re-evaluate fixed (face, barycentric) pairs on a deformed mesh).
void evaluate_samples(const Mesh& mesh, SurfaceSamples& samples);

// Bilinear lookup of `texture` at texture coordinate (u, v) (v up, OBJ convention: v = 0 is the
// bottom row of the image; clamped at the borders). Returns RGB in 0..1 (grey is replicated).
Eigen::Vector3f sample_texture(const Image& texture, float u, float v);

}  // namespace spa::geometry
