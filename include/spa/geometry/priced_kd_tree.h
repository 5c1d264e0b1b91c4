// A static KD-tree over the objects of an assignment problem whose nodes keep the lowest price
// in their subtree (the EMD auction's bid search, emd.h).
//
// An auction bid needs the best and second-best object by reduced cost c(x, y_j) + p_j over all
// objects. Pruning a subtree by (cost to its box) + (lowest price inside it) stays tight as
// prices rise unevenly; pruning by distance plus one global lowest price, as a plain KD-tree
// must, degrades into visiting most of the tree once a few objects are still unpriced
// (measured in docs/BENCHMARKS.md, "kernels": 96 % of bids fell back to such searches).
//
// Objects are numbered by slot, their position in tree order (leaves hold contiguous slots, so
// the objects a bid touches are close in memory); index_of / slot_of convert.
#pragma once
#include <cstdint>
#include <limits>
#include <vector>

namespace spa::geometry {

class PricedKdTree {
 public:
  // y: row-major [n,3] floats, copied. squared: the cost is |x - y|^2 instead of |x - y|.
  PricedKdTree(const float* y, int64_t n, bool squared, int leaf_size = 8);

  int64_t size() const { return static_cast<int64_t>(index_.size()); }
  int32_t index_of(int32_t slot) const { return index_[slot]; }
  int32_t slot_of(int32_t index) const { return slot_[index]; }
  double price(int32_t slot) const { return price_[slot]; }
  // Points are stored contiguously by slot: point(0) is the whole [n,3] buffer in slot order.
  const float* point(int32_t slot) const { return pts_.data() + 3 * slot; }
  const std::vector<double>& prices() const { return price_; }  // by slot
  double min_price() const { return node_min_[0]; }

  // Sets the price of a slot to p >= its current price (auction prices only rise) and updates
  // the subtree minima on its path to the root (O(depth), usually O(1): nothing changes unless
  // the slot was its leaf's cheapest).
  void raise_price(int32_t slot, double p);

  struct BestTwo {
    int32_t j1 = -1, j2 = -1;  // slots, j1 the best
    double t1 = std::numeric_limits<double>::infinity(), t2 = std::numeric_limits<double>::infinity();
    // Considers slot j at value t.
    void offer(double t, int32_t j) {
      if (t < t1) {
        t2 = t1;
        j2 = j1;
        t1 = t;
        j1 = j;
      } else if (t < t2) {
        t2 = t;
        j2 = j;
      }
    }
  };
  // Exact best two slots of cost(x, y_j) + p_j over all objects. `best` may arrive primed with
  // known slots and their values (a bidder's candidate list): those slots are not counted twice,
  // and a tight t2 prunes the search from the start. With skip_mark, slots s whose
  // skip_mark[s] == skip_tag are left out (the objects already on a bidder's list). Returns the
  // number of leaves visited.
  int best_two(const float* x, BestTwo& best, const int32_t* skip_mark = nullptr, int32_t skip_tag = -1) const;

 private:
  struct Node {
    float lo[3], hi[3];
    int32_t left = -1, right = -1;  // children; -1 for a leaf
    int32_t begin = 0, end = 0;     // slot range
    int32_t parent = -1;
  };
  int32_t build(std::vector<int32_t>& order, const float* y, int32_t begin, int32_t end, int32_t parent, int leaf_size);

  bool squared_;
  std::vector<Node> nodes_;
  std::vector<double> node_min_;  // lowest price in each node's subtree
  std::vector<float> pts_;        // [n,3] by slot
  std::vector<double> price_;     // by slot
  std::vector<int32_t> index_, slot_, leaf_of_;
};

}  // namespace spa::geometry
