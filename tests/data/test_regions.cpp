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

// A face takes its first vertex's region unless the other two agree against it.
TEST(Regions, FaceWeightsByMajorityRegion) {
  MatX3i faces(4, 3);
  faces << 0, 1, 2,  // Body, LeftHand, Face: first wins -> Body
      1, 2, 2,       // LeftHand, Face, Face: the two agree -> Face
      1, 1, 0,       // LeftHand, LeftHand, Body -> LeftHand
      3, 1, 1;       // RightHand, LeftHand, LeftHand -> LeftHand
  VecXi vr(4);
  vr << Body, LeftHand, Face, RightHand;
  std::array<float, kNumRegions> w{};
  w.fill(1.0f);
  w[LeftHand] = 4.0f;
  w[Face] = 2.0f;
  const std::vector<float> fw = region_face_weights(faces, vr, w);
  ASSERT_EQ(fw.size(), 4u);
  EXPECT_EQ(fw[0], 1.0f);
  EXPECT_EQ(fw[1], 2.0f);
  EXPECT_EQ(fw[2], 4.0f);
  EXPECT_EQ(fw[3], 4.0f);
  faces(0, 0) = 7;
  EXPECT_THROW(region_face_weights(faces, vr, w), Error);
}

}  // namespace
}  // namespace spa::data
