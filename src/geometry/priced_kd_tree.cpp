#include "spa/geometry/priced_kd_tree.h"

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"

namespace spa::geometry {

namespace {

// Squared distance from x to an axis-aligned box (0 inside); the hot path of every bid.
inline float box_sqdist(const float* lo, const float* hi, const float* x) {
  float d2 = 0;
  for (int d = 0; d < 3; ++d) {
    const float e = std::max(std::max(lo[d] - x[d], 0.0f), x[d] - hi[d]);
    d2 += e * e;
  }
  return d2;
}

}  // namespace

PricedKdTree::PricedKdTree(const float* y, int64_t n, bool squared, int leaf_size) : squared_(squared) {
  SPA_CHECK(n > 0 && n < (int64_t(1) << 31), "PricedKdTree: need 1 <= n < 2^31 objects, got {}", n);
  SPA_CHECK(leaf_size >= 1, "PricedKdTree: leaf_size must be >= 1, got {}", leaf_size);
  std::vector<int32_t> order(n);
  for (int64_t i = 0; i < n; ++i) order[i] = static_cast<int32_t>(i);
  nodes_.reserve(static_cast<size_t>(2 * n / leaf_size + 2));
  build(order, y, 0, static_cast<int32_t>(n), -1, leaf_size);
  index_ = order;
  slot_.resize(n);
  pts_.resize(3 * n);
  for (int64_t s = 0; s < n; ++s) {
    slot_[order[s]] = static_cast<int32_t>(s);
    for (int d = 0; d < 3; ++d) pts_[3 * s + d] = y[3 * order[s] + d];
  }
  leaf_of_.resize(n);
  for (size_t k = 0; k < nodes_.size(); ++k)
    if (nodes_[k].left < 0)
      for (int32_t s = nodes_[k].begin; s < nodes_[k].end; ++s) leaf_of_[s] = static_cast<int32_t>(k);
  price_.assign(n, 0.0);
  node_min_.assign(nodes_.size(), 0.0);
}

int32_t PricedKdTree::build(std::vector<int32_t>& order, const float* y, int32_t begin, int32_t end, int32_t parent,
                            int leaf_size) {
  const int32_t id = static_cast<int32_t>(nodes_.size());
  nodes_.emplace_back();
  Node node;
  node.begin = begin;
  node.end = end;
  node.parent = parent;
  for (int d = 0; d < 3; ++d) {
    node.lo[d] = std::numeric_limits<float>::infinity();
    node.hi[d] = -std::numeric_limits<float>::infinity();
  }
  for (int32_t k = begin; k < end; ++k)
    for (int d = 0; d < 3; ++d) {
      node.lo[d] = std::min(node.lo[d], y[3 * order[k] + d]);
      node.hi[d] = std::max(node.hi[d], y[3 * order[k] + d]);
    }
  if (end - begin > leaf_size) {
    int axis = 0;
    for (int d = 1; d < 3; ++d)
      if (node.hi[d] - node.lo[d] > node.hi[axis] - node.lo[axis]) axis = d;
    const int32_t mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                     [&](int32_t a, int32_t b) { return y[3 * a + axis] < y[3 * b + axis]; });
    node.left = build(order, y, begin, mid, id, leaf_size);
    node.right = build(order, y, mid, end, id, leaf_size);
  }
  nodes_[id] = node;
  return id;
}

void PricedKdTree::raise_price(int32_t slot, double p) {
  const double old = price_[slot];
  price_[slot] = p;
  int32_t k = leaf_of_[slot];
  if (old > node_min_[k]) return;  // not its leaf's cheapest: no minimum changes
  const Node& leaf = nodes_[k];
  double m = price_[leaf.begin];
  for (int32_t s = leaf.begin + 1; s < leaf.end; ++s) m = std::min(m, price_[s]);
  if (m == node_min_[k]) return;
  node_min_[k] = m;
  for (k = leaf.parent; k >= 0; k = nodes_[k].parent) {
    const double up = std::min(node_min_[nodes_[k].left], node_min_[nodes_[k].right]);
    if (up == node_min_[k]) return;
    node_min_[k] = up;
  }
}

int PricedKdTree::best_two(const float* x, BestTwo& b, const int32_t* skip_mark, int32_t skip_tag) const {
  struct Item {
    int32_t node;
    double lb;
  };
  Item stack[160];  // depth-first, nearer child first: at most 2 x depth entries
  int top = 0, leaves = 0;
  auto bound = [&](int32_t k) {
    const float d2 = box_sqdist(nodes_[k].lo, nodes_[k].hi, x);
    return (squared_ ? double(d2) : double(std::sqrt(d2))) + node_min_[k];
  };
  stack[top++] = {0, bound(0)};
  while (top > 0) {
    const Item it = stack[--top];
    if (it.lb >= b.t2) continue;  // nothing inside can beat the second best
    const Node& node = nodes_[it.node];
    if (node.left < 0) {
      ++leaves;
      for (int32_t s = node.begin; s < node.end; ++s) {
        if (s == b.j1 || s == b.j2) continue;  // primed
        if (skip_mark && skip_mark[s] == skip_tag) continue;
        const float* p = pts_.data() + 3 * s;
        const float dx = x[0] - p[0], dy = x[1] - p[1], dz = x[2] - p[2];
        const float d2 = dx * dx + dy * dy + dz * dz;
        b.offer((squared_ ? double(d2) : double(std::sqrt(d2))) + price_[s], s);
      }
      continue;
    }
    const double ll = bound(node.left), lr = bound(node.right);
    const bool left_first = ll <= lr;
    const Item near{left_first ? node.left : node.right, left_first ? ll : lr};
    const Item far{left_first ? node.right : node.left, left_first ? lr : ll};
    if (far.lb < b.t2) stack[top++] = far;
    if (near.lb < b.t2) stack[top++] = near;
  }
  return leaves;
}

}  // namespace spa::geometry
