#include "spa/geometry/knn.h"

#include <ATen/Parallel.h>
#include <nanoflann.hpp>

#include <cstring>
#include <limits>

#include "spa/core/error.h"

namespace spa::geometry {

namespace detail {

struct CloudAdaptor {
  const MatX3f* pts = nullptr;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(pts->rows()); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*pts)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
  template <class BBOX>
  bool kdtree_get_bbox(BBOX&) const { return false; }
};

using NanoTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>,
                                                     CloudAdaptor, 3, uint32_t>;

struct KdTreeImpl {
  MatX3f points;
  CloudAdaptor adaptor;
  std::unique_ptr<NanoTree> tree;
};

}  // namespace detail

namespace {
std::unique_ptr<detail::KdTreeImpl> build(MatX3f points, int leaf_size) {
  SPA_CHECK(leaf_size >= 1, "KdTree: leaf_size must be >= 1, got {}", leaf_size);
  auto impl = std::make_unique<detail::KdTreeImpl>();
  impl->points = std::move(points);
  impl->adaptor.pts = &impl->points;
  impl->tree = std::make_unique<detail::NanoTree>(
      3, impl->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<size_t>(leaf_size)));
  if (impl->points.rows() > 0) impl->tree->buildIndex();
  return impl;
}

void check_cloud(const torch::Tensor& t, const char* name) {
  SPA_CHECK(t.defined(), "knn: '{}' is undefined", name);
  SPA_CHECK(t.dim() == 3 && t.size(2) == 3, "knn: '{}' must be [B,N,3], got {}", name, c10::str(t.sizes()));
  SPA_CHECK(t.is_floating_point(), "knn: '{}' must be floating point, got {}", name, c10::str(t.dtype()));
}
}  // namespace

KdTree::KdTree(const MatX3f& points, int leaf_size) : impl_(build(points, leaf_size)) {}

KdTree::KdTree(const float* xyz, int64_t m, int leaf_size) {
  MatX3f p(m, 3);
  if (m > 0) std::memcpy(p.data(), xyz, sizeof(float) * 3 * m);
  impl_ = build(std::move(p), leaf_size);
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

int64_t KdTree::size() const { return impl_->points.rows(); }
const MatX3f& KdTree::points() const { return impl_->points; }

int KdTree::knn(const float* q, int k, int64_t* idx, float* sqdist) const {
  SPA_CHECK(k >= 1, "KdTree::knn: k must be >= 1, got {}", k);
  int found = 0;
  if (size() > 0) {
    uint32_t small_idx[64];
    std::vector<uint32_t> big_idx;
    uint32_t* tmp = small_idx;
    if (k > 64) {
      big_idx.resize(k);
      tmp = big_idx.data();
    }
    found = static_cast<int>(impl_->tree->knnSearch(q, static_cast<size_t>(k), tmp, sqdist));
    for (int i = 0; i < found; ++i) idx[i] = tmp[i];
  }
  for (int i = found; i < k; ++i) {
    idx[i] = -1;
    sqdist[i] = std::numeric_limits<float>::infinity();
  }
  return found;
}

int64_t KdTree::nearest(const float* q, float* sqdist) const {
  int64_t i;
  float d;
  knn(q, 1, &i, &d);
  if (sqdist) *sqdist = d;
  return i;
}

std::vector<std::pair<int64_t, float>> KdTree::radius(const float* q, float sq_radius, bool sorted) const {
  std::vector<std::pair<int64_t, float>> out;
  if (size() == 0) return out;
  std::vector<std::pair<uint32_t, float>> hits;
  nanoflann::SearchParams params;
  params.sorted = sorted;
  impl_->tree->radiusSearch(q, sq_radius, hits, params);
  out.reserve(hits.size());
  for (const auto& h : hits) out.emplace_back(static_cast<int64_t>(h.first), h.second);
  return out;
}

KnnResult knn_points(const torch::Tensor& query, const torch::Tensor& ref, int k) {
  torch::NoGradGuard no_grad;
  check_cloud(query, "query");
  check_cloud(ref, "ref");
  SPA_CHECK(query.size(0) == ref.size(0), "knn: batch sizes differ: query {} vs ref {}", query.size(0),
            ref.size(0));
  const int64_t B = query.size(0), N = query.size(1), M = ref.size(1);
  SPA_CHECK(k >= 1 && k <= M, "knn: k must be in [1, M = {}], got {}", M, k);
  auto q = query.detach().to(torch::kCPU, torch::kFloat32).contiguous();  // [B,N,3]
  auto r = ref.detach().to(torch::kCPU, torch::kFloat32).contiguous();    // [B,M,3]
  auto idx = torch::empty({B, N, k}, torch::kInt64);                      // [B,N,K]
  auto dist = torch::empty({B, N, k}, torch::kFloat32);                   // [B,N,K]
  for (int64_t b = 0; b < B; ++b) {
    KdTree tree(r[b].data_ptr<float>(), M);
    const float* qb = q[b].data_ptr<float>();
    int64_t* ib = idx[b].data_ptr<int64_t>();
    float* db = dist[b].data_ptr<float>();
    // Grain 256 queries: a 1-NN query is ~1 us, so chunks stay well above the scheduling cost.
    at::parallel_for(0, N, 256, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) tree.knn(qb + 3 * i, k, ib + i * k, db + i * k);
    });
  }
  return {idx.to(query.device()), dist.to(query.device())};
}

torch::Tensor knn_indices(const torch::Tensor& query, const torch::Tensor& ref, int k) {
  return knn_points(query, ref, k).idx;
}

torch::Tensor gather_points(const torch::Tensor& src, const torch::Tensor& idx) {
  SPA_CHECK(src.dim() == 3, "gather_points: src must be [B,M,C], got {}", c10::str(src.sizes()));
  SPA_CHECK(idx.dim() == 2 || idx.dim() == 3, "gather_points: idx must be [B,N] or [B,N,K], got {}", c10::str(idx.sizes()));
  SPA_CHECK(idx.size(0) == src.size(0), "gather_points: batch sizes differ: src {} vs idx {}", src.size(0),
            idx.size(0));
  SPA_CHECK(idx.scalar_type() == torch::kInt64, "gather_points: idx must be int64, got {}", c10::str(idx.dtype()));
  const int64_t B = src.size(0), C = src.size(2);
  auto flat = idx.reshape({B, -1, 1}).expand({B, idx.numel() / std::max<int64_t>(B, 1), C});
  auto out = torch::gather(src, 1, flat.to(src.device()));  // [B,N*K,C]
  std::vector<int64_t> shape(idx.sizes().begin(), idx.sizes().end());
  shape.push_back(C);
  return out.reshape(shape);
}

}  // namespace spa::geometry
