// Private to src/data: a nanoflann k-d tree over the rows of a MatX3f (nearest vertex for region
// labels, radius queries for sample elimination). The geometry area owns the public KdTree; this
// keeps the data area free of a dependency on it.
#pragma once
#include <nanoflann.hpp>

#include "spa/core/types.h"

namespace spa::data::detail {

struct MatCloud {
  const MatX3f* m;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(m->rows()); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*m)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};

using PointTreeBase =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, MatCloud>, MatCloud, 3, uint32_t>;

class PointTree {
 public:
  explicit PointTree(const MatX3f& points)
      : cloud_{&points}, tree_(3, cloud_, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree_.buildIndex();
  }
  // Index of the nearest point and its squared distance.
  uint32_t nearest(const float* q, float* sqdist = nullptr) const {
    uint32_t idx = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float, uint32_t> rs(1);
    rs.init(&idx, &d2);
    tree_.findNeighbors(rs, q, nanoflann::SearchParams());
    if (sqdist) *sqdist = d2;
    return idx;
  }
  // All points within squared radius r2 (unsorted).
  void radius(const float* q, float r2, std::vector<std::pair<uint32_t, float>>& out) const {
    out.clear();
    tree_.radiusSearch(q, r2, out, nanoflann::SearchParams(32, 0, false));
  }

 private:
  MatCloud cloud_;
  PointTreeBase tree_;
};

}  // namespace spa::data::detail
