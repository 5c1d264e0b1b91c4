#include <gtest/gtest.h>

#include "spa/core/error.h"
#include "spa/data/regions.h"

namespace spa::data {
namespace {

TEST(Regions, NearestVertexRegion) {
  MatX3f verts(4, 3);
  verts << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const std::vector<int> vr = {Body, LeftHand, Face, EyesMouth};
  MatX3f pts(5, 3);
  pts << 0.1f, 0, 0, 0.9f, 0.1f, 0, 0, 0.8f, 0.1f, 0, 0.1f, 0.7f, 2, 0, 0;
  const VecXi r = region_labels(pts, verts, vr);
  ASSERT_EQ(r.size(), 5);
  EXPECT_EQ(r[0], Body);
  EXPECT_EQ(r[1], LeftHand);
  EXPECT_EQ(r[2], Face);
  EXPECT_EQ(r[3], EyesMouth);
  EXPECT_EQ(r[4], LeftHand);
  EXPECT_STREQ(region_name(EyesMouth), "eyes_mouth");
  EXPECT_THROW(region_labels(pts, verts, {0, 1}), Error);
}

}  // namespace
}  // namespace spa::data
