#include <gtest/gtest.h>

#include "spa/geometry/knn.h"

namespace spa::geometry {
namespace {

// Brute-force k nearest (indices sorted by distance, ties by index).
std::vector<std::pair<float, int64_t>> brute_knn(const MatX3f& ref, const float* q, int k) {
  std::vector<std::pair<float, int64_t>> d;
  for (int64_t j = 0; j < ref.rows(); ++j) {
    float dx = ref(j, 0) - q[0], dy = ref(j, 1) - q[1], dz = ref(j, 2) - q[2];
    d.emplace_back(dx * dx + dy * dy + dz * dz, j);
  }
  std::sort(d.begin(), d.end());
  d.resize(std::min<size_t>(k, d.size()));
  return d;
}

TEST(Knn, KdTreeMatchesBruteForce) {
  torch::manual_seed(1);
  MatX3f ref(500, 3), q(100, 3);
  auto r = torch::randn({500, 3});
  auto qq = torch::randn({100, 3});
  std::memcpy(ref.data(), r.data_ptr<float>(), sizeof(float) * 1500);
  std::memcpy(q.data(), qq.data_ptr<float>(), sizeof(float) * 300);
  KdTree tree(ref);
  EXPECT_EQ(tree.size(), 500);
  const int k = 7;
  for (int i = 0; i < 100; ++i) {
    int64_t idx[k];
    float d[k];
    ASSERT_EQ(tree.knn(q.row(i).data(), k, idx, d), k);
    auto want = brute_knn(ref, q.row(i).data(), k);
    for (int j = 0; j < k; ++j) {
      EXPECT_NEAR(d[j], want[j].first, 1e-5f);
      EXPECT_EQ(idx[j], want[j].second) << "query " << i << " rank " << j;
    }
    // radius search returns exactly the points within the 4th distance
    auto hits = tree.radius(q.row(i).data(), want[3].first * 1.0001f);
    EXPECT_EQ(hits.size(), 4u);
  }
}

TEST(Knn, FewerPointsThanK) {
  MatX3f ref(2, 3);
  ref << 0, 0, 0, 1, 0, 0;
  KdTree tree(ref);
  float q[3] = {0.9f, 0, 0};
  int64_t idx[4];
  float d[4];
  EXPECT_EQ(tree.knn(q, 4, idx, d), 2);
  EXPECT_EQ(idx[0], 1);
  EXPECT_EQ(idx[1], 0);
  EXPECT_EQ(idx[2], -1);
  EXPECT_TRUE(std::isinf(d[3]));
  KdTree empty(MatX3f(0, 3));
  EXPECT_EQ(empty.nearest(q), -1);
}

TEST(Knn, BatchedMatchesBruteForce) {
  torch::manual_seed(2);
  auto query = torch::rand({3, 300, 3});
  auto ref = torch::rand({3, 200, 3});
  auto res = knn_points(query, ref, 5);
  ASSERT_EQ(res.idx.sizes(), (std::vector<int64_t>{3, 300, 5}));
  auto d = torch::cdist(query, ref).pow(2);  // [B,N,M]
  auto [vals, ids] = d.topk(5, -1, /*largest=*/false, /*sorted=*/true);
  EXPECT_TRUE(torch::allclose(res.sqdist, vals, 1e-4, 1e-5));
  EXPECT_EQ(res.idx.ne(ids).sum().item<int64_t>(), 0);
  // double input, gather differentiable
  auto qd = query.to(torch::kFloat64).requires_grad_(true);
  auto g = gather_points(ref.to(torch::kFloat64), res.idx);  // [B,N,K,3]
  EXPECT_EQ(g.sizes(), (std::vector<int64_t>{3, 300, 5, 3}));
  EXPECT_EQ(knn_indices(qd, ref, 1).sizes(), (std::vector<int64_t>{3, 300, 1}));
}

TEST(Knn, RejectsBadShapes) {
  EXPECT_THROW(knn_points(torch::rand({2, 5, 2}), torch::rand({2, 5, 3}), 1), std::exception);
  EXPECT_THROW(knn_points(torch::rand({2, 5, 3}), torch::rand({3, 5, 3}), 1), std::exception);
  EXPECT_THROW(knn_points(torch::rand({2, 5, 3}), torch::rand({2, 4, 3}), 5), std::exception);
}

}  // namespace
}  // namespace spa::geometry
