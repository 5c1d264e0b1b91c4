#include <gtest/gtest.h>

#include "spa/core/error.h"
#include "spa/export/gltf_export.h"
#include "test_util.h"

using namespace spa;

namespace {
// A two-bone "arm": a box along +x skinned to a root and a child joint, with a weight ramp.
exporter::RiggedMesh make_arm() {
  exporter::RiggedMesh rig;
  const int n = 5;  // rings along x
  MatX3f V(4 * n, 3);
  for (int i = 0; i < n; ++i) {
    const float x = i * 0.25f;
    V.row(4 * i + 0) << x, -0.1f, -0.1f;
    V.row(4 * i + 1) << x, 0.1f, -0.1f;
    V.row(4 * i + 2) << x, 0.1f, 0.1f;
    V.row(4 * i + 3) << x, -0.1f, 0.1f;
  }
  std::vector<std::array<int, 3>> F;
  for (int i = 0; i + 1 < n; ++i)
    for (int k = 0; k < 4; ++k) {
      const int a = 4 * i + k, b = 4 * i + (k + 1) % 4, c = a + 4, d = b + 4;
      F.push_back({a, b, d});
      F.push_back({a, d, c});
    }
  rig.mesh.vertices = V;
  rig.mesh.faces.resize(static_cast<int64_t>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) rig.mesh.faces.row(f) << F[f][0], F[f][1], F[f][2];
  rig.mesh.colors = MatX3u8::Constant(V.rows(), 3, 0);
  for (int64_t v = 0; v < V.rows(); ++v) rig.mesh.colors(v, 0) = static_cast<uint8_t>(v * 10);
  rig.rest_joints.resize(3, 3);
  rig.rest_joints << 0, 0, 0, 0.5f, 0, 0, 1.0f, 0, 0;
  rig.parents = {-1, 0, 1};
  rig.joint_names = {"root", "elbow", "tip"};
  rig.weights = MatXf::Zero(V.rows(), 3);
  for (int64_t v = 0; v < V.rows(); ++v) {
    const float t = std::clamp(V(v, 0) / 1.0f, 0.f, 1.f);
    rig.weights(v, 0) = 1 - t;
    rig.weights(v, 1) = t;
  }
  return rig;
}
}  // namespace

TEST(GltfExport, RoundTripKeepsGeometrySkeletonAndWeights) {
  test::TempDir dir;
  const auto rig = make_arm();
  exporter::write_glb(dir / "arm.glb", rig);
  const auto back = exporter::read_glb(dir / "arm.glb");
  EXPECT_TRUE(test::all_close(back.mesh.vertices.cast<double>(), rig.mesh.vertices.cast<double>(), 0, 1e-6));
  EXPECT_EQ(back.mesh.faces, rig.mesh.faces);
  EXPECT_EQ(back.mesh.colors, rig.mesh.colors);
  EXPECT_EQ(back.parents, rig.parents);
  EXPECT_EQ(back.joint_names, rig.joint_names);
  EXPECT_TRUE(test::all_close(back.rest_joints.cast<double>(), rig.rest_joints.cast<double>(), 0, 1e-6));
  EXPECT_TRUE(test::all_close(back.weights.cast<double>(), rig.weights.cast<double>(), 0, 1e-6));
}

TEST(GltfExport, KeepsTopFourWeightsRenormalised) {
  test::TempDir dir;
  auto rig = make_arm();
  // 6 joints in a chain; vertex 0 spreads weight over all of them.
  rig.rest_joints.resize(6, 3);
  for (int j = 0; j < 6; ++j) rig.rest_joints.row(j) << 0.2f * j, 0, 0;
  rig.parents = {-1, 0, 1, 2, 3, 4};
  rig.joint_names.clear();
  rig.weights = MatXf::Zero(rig.mesh.num_vertices(), 6);
  rig.weights.col(0).setOnes();
  rig.weights.row(0) << 0.3f, 0.25f, 0.2f, 0.15f, 0.06f, 0.04f;
  exporter::write_glb(dir / "six.glb", rig);
  const auto back = exporter::read_glb(dir / "six.glb");
  EXPECT_NEAR(back.weights.row(0).sum(), 1.0, 1e-6);
  EXPECT_EQ(back.weights(0, 4), 0.f);
  EXPECT_EQ(back.weights(0, 5), 0.f);
  EXPECT_NEAR(back.weights(0, 0), 0.3 / 0.9, 1e-6);
  EXPECT_EQ(back.joint_names[3], "joint_3");
}

TEST(GltfExport, RejectsInconsistentShapes) {
  test::TempDir dir;
  auto rig = make_arm();
  rig.weights = MatXf::Zero(3, 3);
  EXPECT_THROW(exporter::write_glb(dir / "bad.glb", rig), Error);
  EXPECT_FALSE(fs::exists(dir / "bad.glb"));
  EXPECT_THROW(exporter::read_glb(dir / "missing.glb"), Error);
}

TEST(GltfExport, SmplxNamesHave55Joints) {
  EXPECT_EQ(exporter::smplx_joint_names().size(), 55u);
  EXPECT_EQ(exporter::smplx_joint_names()[54], "right_thumb3");
}
