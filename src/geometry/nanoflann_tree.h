// Private: the nanoflann types behind spa::geometry::KdTree (knn.cpp).
#pragma once
#include <nanoflann.hpp>

#include "spa/geometry/knn.h"

namespace spa::geometry::detail {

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

}  // namespace spa::geometry::detail
