// Nearest neighbours between point sets: the one KD-tree on an N x 3 cloud (nanoflann) that every
// area uses (data's region labels and sample elimination, eval's masks, the meshers' spacing,
// the surface metrics), and batched tensor front ends used by the losses (Chamfer, EMD candidate
// lists, appearance K-NN). Letters: B batch, N query points, M reference points, K neighbours.
#pragma once
#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "spa/core/types.h"

namespace spa::geometry {

namespace detail {
struct KdTreeImpl;
}

// KD-tree over a copy of `points` (#M by 3). Queries are const and thread-safe.
class KdTree {
 public:
  // leaf_size: points per leaf (16 measured best in bench kernels; queries return the same
  // neighbours whatever it is, only exact ties may resolve to another index).
  explicit KdTree(const MatX3f& points, int leaf_size = 16);
  // Builds from a raw row-major [M,3] float buffer (copied).
  KdTree(const float* xyz, int64_t m, int leaf_size = 16);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;

  int64_t size() const;
  const MatX3f& points() const;

  // The k nearest points of q (3 floats), ascending by distance: writes min(k, size()) indices
  // and squared distances and returns that count; the remaining slots get index -1 and +inf.
  int knn(const float* q, int k, int64_t* idx, float* sqdist) const;
  // Nearest point of q; returns its index (-1 for an empty tree), squared distance in *sqdist.
  int64_t nearest(const float* q, float* sqdist = nullptr) const;
  // Every point with squared distance <= sq_radius: (index, squared distance), ascending by
  // distance, or in the tree's visiting order when !sorted (cheaper; deterministic).
  std::vector<std::pair<int64_t, float>> radius(const float* q, float sq_radius, bool sorted = true) const;

 private:
  std::unique_ptr<detail::KdTreeImpl> impl_;
};

// K nearest neighbours of every query point in the reference set of the same batch item.
struct KnnResult {
  torch::Tensor idx;     // [B,N,K] int64, ascending distance
  torch::Tensor sqdist;  // [B,N,K] float32 squared distances (no grad)
};

// query [B,N,3] and ref [B,M,3] (any floating dtype, any device; searched on the CPU in float32,
// multi-threaded over queries with at::parallel_for). k <= M. The result is on query's device.
KnnResult knn_points(const torch::Tensor& query, const torch::Tensor& ref, int k);
// Indices only: [B,N,K] int64 (no grad).
torch::Tensor knn_indices(const torch::Tensor& query, const torch::Tensor& ref, int k);

// Rows of src [B,M,C] at idx [B,N] or [B,N,K] int64 -> [B,N,C] or [B,N,K,C] (differentiable in src).
torch::Tensor gather_points(const torch::Tensor& src, const torch::Tensor& idx);

}  // namespace spa::geometry
