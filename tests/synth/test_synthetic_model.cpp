// Tests of the synthetic body model (spa/synth/synthetic_model.h, docs/METHOD.md section 12): a closed,
// manifold, outward, mirror-symmetric surface with human proportions; weights and regressor
// invariants; localised expressions; hand PCA; numpy reads the file; determinism; and strong
// bends posed by linear blend skinning (an independent implementation here) neither flip nor
// collapse triangles and keep the volume of the bent limb.
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <set>

#include "spa/synth/synthetic_model.h"
#include "spa/core/error.h"
#include "spa/io/npz.h"
#include "test_util.h"

namespace spa::body {
using namespace spa::synth;  // the generator under test
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

const SyntheticBody& model() {
  static const SyntheticBody b = [] {
    SyntheticModelOptions o;
    o.target_vertices = 3000;
    o.layout = "v1.1";
    return build_synthetic_body(o);
  }();
  return b;
}

Vec3 vert(const SyntheticBody& b, int v) { return b.v_template.row(v).transpose(); }

// The joint at the mirrored position (docs/METHOD.md section 12 joint order).
int mirror_joint(int j) {
  static const int pairs[][2] = {{1, 2}, {4, 5}, {7, 8}, {10, 11}, {13, 14}, {16, 17}, {18, 19}, {20, 21}, {23, 24}};
  for (auto& pr : pairs) {
    if (j == pr[0]) return pr[1];
    if (j == pr[1]) return pr[0];
  }
  if (j >= 25 && j < 40) return j + 15;
  if (j >= 40) return j - 15;
  return j;
}

std::vector<int> dominant_joint(const SyntheticBody& b) {
  std::vector<int> d(b.v_template.rows());
  for (int v = 0; v < int(d.size()); ++v) b.weights.row(v).maxCoeff(&d[v]);
  return d;
}

// ---- surface -------------------------------------------------------------------------------

TEST(SyntheticModel, ClosedManifoldOutward) {
  const auto& b = model();
  const int V = int(b.v_template.rows()), F = int(b.faces.rows());
  EXPECT_GT(V, 2400);
  EXPECT_LT(V, 3600);
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) {
      int a = b.faces(f, k), c = b.faces(f, (k + 1) % 3);
      ASSERT_NE(a, c) << "degenerate face " << f;
      directed[{a, c}]++;
    }
  for (const auto& [e, n] : directed) {
    ASSERT_EQ(n, 1) << "edge " << e.first << "-" << e.second << " used twice in one direction";
    ASSERT_EQ(directed.count({e.second, e.first}), 1u) << "edge " << e.first << "-" << e.second << " has one face";
  }
  // Vertex manifoldness: the faces around each vertex form a single fan.
  std::vector<std::vector<std::pair<int, int>>> fan(V);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) fan[b.faces(f, k)].push_back({b.faces(f, (k + 1) % 3), b.faces(f, (k + 2) % 3)});
  for (int v = 0; v < V; ++v) {
    ASSERT_GE(fan[v].size(), 3u) << "vertex " << v;
    std::map<int, int> next;
    for (auto [x, y] : fan[v]) next[x] = y;
    int start = fan[v][0].first, cur = start;
    size_t steps = 0;
    do {
      cur = next.at(cur);
      ++steps;
    } while (cur != start && steps <= fan[v].size());
    ASSERT_EQ(steps, fan[v].size()) << "vertex " << v << " is not a manifold vertex";
  }
  // Components: the body and two eyeballs, each enclosing positive volume (outward normals).
  std::vector<int> comp(V, -1);
  std::vector<std::vector<int>> adj(V);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) adj[b.faces(f, k)].push_back(b.faces(f, (k + 1) % 3));
  int nc = 0;
  for (int v = 0; v < V; ++v) {
    if (comp[v] >= 0) continue;
    std::vector<int> stack{v};
    comp[v] = nc;
    while (!stack.empty()) {
      int x = stack.back();
      stack.pop_back();
      for (int y : adj[x])
        if (comp[y] < 0) comp[y] = nc, stack.push_back(y);
    }
    ++nc;
  }
  ASSERT_EQ(nc, 3);
  std::vector<double> vol(nc, 0);
  for (int f = 0; f < F; ++f) {
    Vec3 a = vert(b, b.faces(f, 0)), c = vert(b, b.faces(f, 1)), d = vert(b, b.faces(f, 2));
    vol[comp[b.faces(f, 0)]] += a.dot(c.cross(d)) / 6;
  }
  std::sort(vol.begin(), vol.end());
  EXPECT_GT(vol[0], 4e-6);            // an eyeball: 4/3 pi r^3 with r ~ 1 cm
  EXPECT_NEAR(vol[0], vol[1], 1e-12);  // mirror twins
  EXPECT_GT(vol[2], 0.04);             // a person: ~0.06-0.07 m^3
  EXPECT_LT(vol[2], 0.1);
  // Per face: the normal points away from the nearest joint's bone region on average.
  int outward = 0;
  for (int f = 0; f < F; ++f) {
    Vec3 a = vert(b, b.faces(f, 0)), c = vert(b, b.faces(f, 1)), d = vert(b, b.faces(f, 2));
    Vec3 n = (c - a).cross(d - a), cen = (a + c + d) / 3;
    int j;
    b.weights.row(b.faces(f, 0)).maxCoeff(&j);
    outward += n.dot(cen - b.joints.row(j).transpose()) > 0;
  }
  EXPECT_GT(outward, 0.9 * F);
}

TEST(SyntheticModel, MirrorSymmetric) {
  const auto& b = model();
  const int V = int(b.v_template.rows());
  ASSERT_EQ(int(b.mirror.size()), V);
  std::set<std::array<int, 3>> faces;
  for (int f = 0; f < b.faces.rows(); ++f) {
    std::array<int, 3> t = {b.faces(f, 0), b.faces(f, 1), b.faces(f, 2)};
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    faces.insert(t);
  }
  for (int v = 0; v < V; ++v) {
    int m = b.mirror[v];
    ASSERT_EQ(b.mirror[m], v);
    ASSERT_EQ(b.v_template(m, 0), -b.v_template(v, 0)) << "vertex " << v;
    ASSERT_EQ(b.v_template(m, 1), b.v_template(v, 1));
    ASSERT_EQ(b.v_template(m, 2), b.v_template(v, 2));
    for (int j = 0; j < 55; ++j) ASSERT_NEAR(b.weights(m, mirror_joint(j)), b.weights(v, j), 1e-12) << v << " " << j;
    for (int c = 0; c < b.shapedirs.cols(); c += 37) {
      ASSERT_NEAR(b.shapedirs(3 * m, c), -b.shapedirs(3 * v, c), 1e-12);
      ASSERT_NEAR(b.shapedirs(3 * m + 1, c), b.shapedirs(3 * v + 1, c), 1e-12);
    }
  }
  // Mirrored faces exist with reversed orientation.
  for (int f = 0; f < b.faces.rows(); ++f) {
    std::array<int, 3> t = {b.mirror[b.faces(f, 0)], b.mirror[b.faces(f, 2)], b.mirror[b.faces(f, 1)]};
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    ASSERT_TRUE(faces.count(t)) << "face " << f << " has no mirror";
  }
}

TEST(SyntheticModel, HumanProportions) {
  const auto& b = model();
  const auto& J = b.joints;
  auto len = [&](int a, int c) { return (J.row(a) - J.row(c)).norm(); };
  double height = b.v_template.col(1).maxCoeff() - b.v_template.col(1).minCoeff();
  EXPECT_NEAR(height, 1.70, 0.05);
  EXPECT_NEAR(len(1, 4), 0.37, 0.015);
  EXPECT_NEAR(len(4, 7), 0.41, 0.015);
  EXPECT_NEAR(len(16, 18), 0.27, 0.015);
  EXPECT_NEAR(len(18, 20), 0.25, 0.015);
  EXPECT_NEAR(b.v_template.col(0).maxCoeff(), 0.85, 0.03);  // fingertips
  EXPECT_NEAR(b.v_template.col(0).minCoeff(), -0.85, 0.03);
  // Face towards +z: the nose is the front-most point of the head.
  EXPECT_GT(J(23, 0), 0);  // left eye at +x
  EXPECT_GT(J(23, 2), J(15, 2));
  // Parents as in docs/METHOD.md section 12.
  const std::vector<int> parents = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                                    17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                                    37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
  EXPECT_EQ(b.parents, parents);
}

TEST(SyntheticModel, FingersAndLegsAreSeparate) {
  const auto& b = model();
  const auto dom = dominant_joint(b);
  const int V = int(b.v_template.rows());
  // Distal and middle phalanges of different fingers never come closer than 2 mm.
  auto finger_of = [](int j) { return (j >= 25 && j < 37 && (j - 25) % 3 != 0) ? (j - 25) / 3 : -1; };
  double closest = 1e9;
  for (int a = 0; a < V; ++a) {
    int fa = finger_of(dom[a]);
    if (fa < 0) continue;
    for (int c = 0; c < V; ++c) {
      int fc = finger_of(dom[c]);
      if (fc < 0 || fc == fa) continue;
      closest = std::min(closest, (vert(b, a) - vert(b, c)).norm());
    }
  }
  EXPECT_GT(closest, 0.002);
  // Knees and shins of the two legs stay far apart; no weight bleeds across.
  double gap = 1e9;
  for (int a = 0; a < V; ++a) {
    if (dom[a] != 4 && dom[a] != 7) continue;
    for (int c = 0; c < V; ++c)
      if (dom[c] == 5 || dom[c] == 8) gap = std::min(gap, (vert(b, a) - vert(b, c)).norm());
    for (int j : {2, 5, 8, 11}) ASSERT_EQ(b.weights(a, j), 0.0) << "left leg vertex " << a << " has weight on " << j;
  }
  EXPECT_GT(gap, 0.02);
  for (int a = 0; a < V; ++a) {
    if (dom[a] != 27) continue;  // left index tip
    for (int j = 28; j < 40; ++j) ASSERT_EQ(b.weights(a, j), 0.0) << "index tip vertex " << a << " weight on " << j;
  }
}

// ---- weights, regressor, blendshapes, hands --------------------------------------------------

TEST(SyntheticModel, WeightsAndRegressor) {
  const auto& b = model();
  const int V = int(b.v_template.rows());
  ASSERT_EQ(b.weights.rows(), V);
  ASSERT_EQ(b.weights.cols(), 55);
  EXPECT_GE(b.weights.minCoeff(), 0.0);
  EXPECT_LT((b.weights.rowwise().sum().array() - 1).abs().maxCoeff(), 1e-12);
  ASSERT_EQ(b.j_regressor.rows(), 55);
  ASSERT_EQ(b.j_regressor.cols(), V);
  EXPECT_GE(b.j_regressor.minCoeff(), 0.0);
  EXPECT_LT((b.j_regressor.rowwise().sum().array() - 1).abs().maxCoeff(), 1e-12);
  Eigen::MatrixXd J = b.j_regressor * b.v_template;
  EXPECT_TRUE(test::all_close(J, b.joints, 0, 1e-12));
  // The designed joints are reproduced exactly (pelvis at y = -0.30, left wrist at x = 0.705).
  EXPECT_NEAR(J(0, 1), -0.30, 1e-9);
  EXPECT_NEAR(J(20, 0), 0.705, 1e-9);
  // Every body joint dominates some vertices (weights not degenerate); each vertex weight row
  // has few non-zeros (local).
  auto dom = dominant_joint(b);
  std::vector<int> count(55, 0);
  for (int d : dom) count[d]++;
  for (int j : {0, 1, 3, 4, 6, 7, 9, 10, 12, 13, 15, 16, 18, 20, 22, 23, 25, 26, 27, 37, 38, 39}) EXPECT_GT(count[j], 0) << j;
  // Smooth across the elbow: along the upper arm to the forearm the elbow weight rises gradually.
  int band = 0;
  for (int v = 0; v < V; ++v)
    if (b.weights(v, 18) > 0.2 && b.weights(v, 18) < 0.8) ++band;
  EXPECT_GT(band, 20);
}

TEST(SyntheticModel, ShapeExpressionAndPoseDirections) {
  const auto& b = model();
  const int V = int(b.v_template.rows());
  ASSERT_EQ(b.num_betas, 300);
  ASSERT_EQ(b.num_expression, 100);
  ASSERT_EQ(b.shapedirs.rows(), 3 * V);
  ASSERT_EQ(b.shapedirs.cols(), 400);
  ASSERT_EQ(b.posedirs.cols(), 486);
  std::vector<char> face(V, 0);
  for (int v : b.face_vertices) face[v] = 1;
  ASSERT_GT(b.face_vertices.size(), 50u);
  for (int v = 0; v < V; ++v)
    if (!face[v])
      for (int c = 300; c < 400; ++c)
        for (int k = 0; k < 3; ++k) ASSERT_EQ(b.shapedirs(3 * v + k, c), 0.0) << "expression " << c << " moves vertex " << v;
  for (int c = 300; c < 400; ++c) EXPECT_GT(b.shapedirs.col(c).norm(), 0) << "expression " << c << " is empty";
  for (int c = 0; c < 300; ++c) EXPECT_GT(b.shapedirs.col(c).norm(), 0) << "shape " << c << " is empty";
  // beta0 = +1 makes the body taller, beta2 lengthens the legs (soles stay).
  auto height_with = [&](int c, double beta) {
    double lo = 1e9, hi = -1e9;
    for (int v = 0; v < V; ++v) {
      double y = b.v_template(v, 1) + beta * b.shapedirs(3 * v + 1, c);
      lo = std::min(lo, y), hi = std::max(hi, y);
    }
    return hi - lo;
  };
  double h0 = height_with(0, 0);
  EXPECT_GT(height_with(0, 1) - h0, 0.04);
  EXPECT_GT(height_with(2, 1) - h0, 0.03);
  // Meaningful components dominate the random ones.
  EXPECT_GT(b.shapedirs.col(0).norm(), 3 * b.shapedirs.col(100).norm());
  // Pose correctives exist for the knees and elbows (bulge) and are symmetric left/right.
  auto col = [](int j, int r, int c) { return 9 * (j - 1) + 3 * r + c; };
  EXPECT_GT(b.posedirs.col(col(4, 0, 0)).norm(), 1e-3);
  EXPECT_NEAR(b.posedirs.col(col(18, 1, 1)).norm(), b.posedirs.col(col(19, 1, 1)).norm(), 1e-9);
}

TEST(SyntheticModel, HandPcaAndMean) {
  const auto& b = model();
  Eigen::MatrixXd I = Eigen::MatrixXd::Identity(45, 45);
  EXPECT_TRUE(test::all_close(b.hands_components_l * b.hands_components_l.transpose(), I, 0, 1e-12));
  EXPECT_TRUE(test::all_close(b.hands_components_r * b.hands_components_r.transpose(), I, 0, 1e-12));
  for (int k = 0; k < 15; ++k) {
    EXPECT_NEAR(b.hands_mean_r[3 * k], b.hands_mean_l[3 * k], 1e-15);
    EXPECT_NEAR(b.hands_mean_r[3 * k + 1], -b.hands_mean_l[3 * k + 1], 1e-15);
    EXPECT_NEAR(b.hands_mean_r[3 * k + 2], -b.hands_mean_l[3 * k + 2], 1e-15);
  }
  // Relaxed curl: every finger joint flexes a little towards the palm (-z for the left hand).
  for (int k = 0; k < 12; ++k) {
    EXPECT_LT(b.hands_mean_l[3 * k + 2], -0.1);
    EXPECT_GT(b.hands_mean_l[3 * k + 2], -0.6);
  }
}

TEST(SyntheticModel, LandmarksOnTheFace) {
  const auto& b = model();
  ASSERT_EQ(b.lmk_faces_idx.size(), 51u);
  for (int i = 0; i < 51; ++i) {
    int f = int(b.lmk_faces_idx[i]);
    ASSERT_GE(f, 0);
    ASSERT_LT(f, b.faces.rows());
    EXPECT_NEAR(b.lmk_bary_coords.row(i).sum(), 1.0, 1e-12);
    EXPECT_GE(b.lmk_bary_coords.row(i).minCoeff(), -1e-12);
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) p += b.lmk_bary_coords(i, k) * vert(b, b.faces(f, k));
    EXPECT_GT(p.y(), b.joints(12, 1)) << "landmark " << i;  // above the neck
    EXPECT_GT(p.z(), b.joints(15, 2) + 0.02) << "landmark " << i;  // on the front of the head
  }
  ASSERT_EQ(b.dynamic_lmk_faces_idx.size(), 79u * 17u);
}

// ---- file ----------------------------------------------------------------------------------

TEST(SyntheticModel, NumpyLoadsTheFile) {
  SPA_REQUIRE_NUMPY();
  test::TempDir dir("synthetic_model");
  const auto path = dir / "model.npz";
  io::write_npz(path, to_npz(model()));
  std::string out;
  const char* script = R"(
import sys, numpy as np
z = np.load(sys.argv[1])
V = z['v_template'].shape[0]
want = {'v_template': ((V, 3), 'f8'), 'shapedirs': ((V, 3, 400), 'f8'), 'posedirs': ((V, 3, 486), 'f8'),
        'J_regressor': ((55, V), 'f8'), 'weights': ((V, 55), 'f8'), 'kintree_table': ((2, 55), 'u4'),
        'hands_componentsl': ((45, 45), 'f8'), 'hands_componentsr': ((45, 45), 'f8'),
        'hands_meanl': ((45,), 'f8'), 'hands_meanr': ((45,), 'f8'), 'lmk_faces_idx': ((51,), 'i8'),
        'lmk_bary_coords': ((51, 3), 'f8'), 'dynamic_lmk_faces_idx': ((79, 17), 'i8'),
        'dynamic_lmk_bary_coords': ((79, 17, 3), 'f8'), 'vt': ((V, 2), 'f8')}
for k, (shape, dt) in want.items():
    a = z[k]
    assert a.shape == shape, (k, a.shape, shape)
    assert a.dtype == np.dtype(dt), (k, a.dtype, dt)
f = z['f']
assert f.dtype == np.uint32 and f.shape[1] == 3 and f.max() < V
kt = z['kintree_table']
assert kt[0, 0] == 0xFFFFFFFF and list(kt[1]) == list(range(55))
assert abs(z['weights'].sum(1) - 1).max() < 1e-12
J = z['J_regressor'] @ z['v_template']
assert abs(J[0] - [0, -0.3, 0]).max() < 1e-9, J[0]
C = z['hands_componentsl']
assert abs(C @ C.T - np.eye(45)).max() < 1e-12
print('ok', V, f.shape[0])
)";
  ASSERT_EQ(test::run_python(script, {path.string()}, &out), 0) << out;
  EXPECT_NE(out.find("ok"), std::string::npos) << out;
  // Our own reader agrees.
  auto z = io::read_npz(path);
  EXPECT_EQ(z.at("weights").shape, (std::vector<int64_t>{model().v_template.rows(), 55}));
}

TEST(SyntheticModel, DeterministicAndLayouts) {
  SyntheticModelOptions o;
  o.target_vertices = 2000;
  o.layout = "v1.0";
  o.seed = 7;
  auto a = build_synthetic_body(o), b = build_synthetic_body(o);
  EXPECT_EQ(a.v_template, b.v_template);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.shapedirs, b.shapedirs);
  EXPECT_EQ(a.posedirs, b.posedirs);
  EXPECT_EQ(a.hands_components_l, b.hands_components_l);
  EXPECT_EQ(a.shapedirs.cols(), 20);
  auto z = to_npz(a);
  EXPECT_EQ(z.at("shapedirs").shape, (std::vector<int64_t>{a.v_template.rows(), 3, 20}));
  o.seed = 8;
  auto c = build_synthetic_body(o);
  EXPECT_EQ(a.v_template, c.v_template);  // geometry is seed independent
  EXPECT_NE(a.hands_components_l, c.hands_components_l);
  o.layout = "v2";
  EXPECT_THROW(build_synthetic_body(o), spa::Error);
}

// ---- strong poses ----------------------------------------------------------------------------

Mat3 rodrigues(const Vec3& r) {
  double a = (r + Vec3::Constant(1e-8)).norm();
  Vec3 k = r / a;
  Mat3 K;
  K << 0, -k.z(), k.y(), k.z(), 0, -k.x(), -k.y(), k.x(), 0;
  return Mat3::Identity() + std::sin(a) * K + (1 - std::cos(a)) * K * K;
}

// LBS with pose correctives, as docs/METHOD.md section 12 describes (zero shape). pose: [55] axis-angles.
Eigen::MatrixXd lbs(const SyntheticBody& b, const std::vector<Vec3>& pose, bool correctives, std::vector<Mat4>* A_out = nullptr) {
  const int V = int(b.v_template.rows());
  std::vector<Mat3> R(55);
  for (int j = 0; j < 55; ++j) R[j] = rodrigues(pose[j]);
  Eigen::VectorXd feat(486);
  for (int j = 1; j < 55; ++j) {
    Mat3 d = R[j] - Mat3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) feat[9 * (j - 1) + 3 * r + c] = d(r, c);
  }
  Eigen::VectorXd vp = Eigen::Map<const Eigen::VectorXd>(b.v_template.data(), 3 * V);  // row-major [V,3]
  if (correctives) vp += b.posedirs * feat;
  std::vector<Mat4> G(55), A(55);
  for (int j = 0; j < 55; ++j) {
    Mat4 L = Mat4::Identity();
    L.block<3, 3>(0, 0) = R[j];
    Vec3 Jj = b.joints.row(j).transpose();
    L.block<3, 1>(0, 3) = b.parents[j] < 0 ? Jj : Vec3(Jj - b.joints.row(b.parents[j]).transpose());
    G[j] = b.parents[j] < 0 ? L : G[b.parents[j]] * L;
    A[j] = G[j];
    A[j].block<3, 1>(0, 3) -= G[j].block<3, 3>(0, 0) * Jj;
  }
  Eigen::MatrixXd out(V, 3);
  for (int v = 0; v < V; ++v) {
    Mat4 T = Mat4::Zero();
    for (int j = 0; j < 55; ++j)
      if (b.weights(v, j) != 0) T += b.weights(v, j) * A[j];
    out.row(v) = (T.block<3, 3>(0, 0) * vp.segment<3>(3 * v) + T.block<3, 1>(0, 3)).transpose();
  }
  if (A_out) *A_out = A;
  return out;
}

struct PoseQuality {
  int flipped = 0;
  double min_area_ratio = 1e9;
  std::map<int, int> flipped_by_joint;  // dominant joint -> count (for the failure message)
  std::string report() const {
    std::string s;
    for (auto [j, n] : flipped_by_joint) s += " joint " + std::to_string(j) + ": " + std::to_string(n);
    return s;
  }
};

// A face is flipped when its posed normal turns against the normal that the face's own blended
// transform (the average of its vertices' LBS matrices) gives: a local inversion of skinning.
PoseQuality quality(const SyntheticBody& b, const Eigen::MatrixXd& P, const std::vector<Mat4>& A) {
  PoseQuality q;
  for (int f = 0; f < b.faces.rows(); ++f) {
    Vec3 r[3], p[3];
    Eigen::RowVectorXd w = Eigen::RowVectorXd::Zero(55);
    for (int k = 0; k < 3; ++k) {
      r[k] = vert(b, b.faces(f, k));
      p[k] = P.row(b.faces(f, k)).transpose();
      w += b.weights.row(b.faces(f, k));
    }
    int j;
    w.maxCoeff(&j);
    Vec3 n0 = (r[1] - r[0]).cross(r[2] - r[0]), n1 = (p[1] - p[0]).cross(p[2] - p[0]);
    Mat3 T = Mat3::Zero();
    for (int k = 0; k < 3; ++k)
      for (int jj = 0; jj < 55; ++jj) T += b.weights(b.faces(f, k), jj) * A[jj].block<3, 3>(0, 0);
    Vec3 expect = T.inverse().transpose() * n0;
    if (n1.dot(expect) <= 0) {
      ++q.flipped, ++q.flipped_by_joint[j];
      Vec3 c = (r[0] + r[1] + r[2]) / 3;
      std::printf("flipped face %d (dominant joint %d) at rest (%.3f %.3f %.3f)\n", f, j, c.x(), c.y(), c.z());
    }
    q.min_area_ratio = std::min(q.min_area_ratio, n1.norm() / n0.norm());
  }
  return q;
}

// Volume of the vertices dominated by `joints`, as cones from `apex` (exact for a rigidly moving
// cut, so only the deformation of the region changes it).
double region_volume(const SyntheticBody& b, const Eigen::MatrixXd& P, const std::set<int>& joints, const Vec3& apex) {
  auto dom = dominant_joint(b);
  double vol = 0;
  for (int f = 0; f < b.faces.rows(); ++f) {
    bool in = true;
    for (int k = 0; k < 3; ++k) in &= joints.count(dom[b.faces(f, k)]) > 0;
    if (!in) continue;
    Vec3 a = P.row(b.faces(f, 0)).transpose() - apex, c = P.row(b.faces(f, 1)).transpose() - apex,
         d = P.row(b.faces(f, 2)).transpose() - apex;
    vol += a.dot(c.cross(d)) / 6;
  }
  return vol;
}

TEST(SyntheticModel, RestPoseGivesTemplate) {
  const auto& b = model();
  std::vector<Vec3> pose(55, Vec3::Zero());
  Eigen::MatrixXd P = lbs(b, pose, true);
  EXPECT_TRUE(test::all_close(P, b.v_template, 0, 1e-12));
}

TEST(SyntheticModel, StrongBendsNeitherFlipNorCollapse) {
  const auto& b = model();
  const double deg = M_PI / 180;
  std::vector<Vec3> pose(55, Vec3::Zero());
  const double elbow_deg = std::getenv("SPA_TEST_ELBOW") ? std::atof(std::getenv("SPA_TEST_ELBOW")) : 90;
  const double knee_deg = std::getenv("SPA_TEST_KNEE") ? std::atof(std::getenv("SPA_TEST_KNEE")) : 90;
  pose[18] = Vec3(0, -elbow_deg * deg, 0);  // left elbow flexed forwards
  pose[19] = Vec3(0, elbow_deg * deg, 0);   // right elbow
  pose[4] = Vec3(knee_deg * deg, 0, 0);     // knees flexed backwards
  pose[5] = Vec3(knee_deg * deg, 0, 0);
  pose[20] = Vec3(0, 0, -45 * deg);     // left wrist down
  pose[21] = Vec3(0, 0, 45 * deg);
  pose[1] = Vec3(-60 * deg, 0, 0);      // hips flexed forwards
  pose[2] = Vec3(-60 * deg, 0, 0);
  pose[16] = Vec3(0, 0, -60 * deg);     // left arm down
  pose[17] = Vec3(0, 0, 60 * deg);
  for (int j = 25; j < 37; ++j) pose[j] = Vec3(0, 0, -80 * deg);  // left fingers curled
  for (int j = 40; j < 52; ++j) pose[j] = Vec3(0, 0, 80 * deg);
  std::vector<Mat4> A;
  Eigen::MatrixXd P = lbs(b, pose, true, &A);
  PoseQuality q = quality(b, P, A);
  EXPECT_EQ(q.flipped, 0) << q.report();
  EXPECT_GT(q.min_area_ratio, 0.05);
  // Volume of the elbow region (upper arm + forearm vertices), cones from the elbow joint.
  std::vector<Vec3> rest(55, Vec3::Zero());
  Eigen::MatrixXd P0 = lbs(b, rest, true);
  std::vector<Vec3> elbow_only(55, Vec3::Zero());
  elbow_only[18] = pose[18];
  elbow_only[4] = pose[4];
  Eigen::MatrixXd P1 = lbs(b, elbow_only, true);
  Vec3 elbow = b.joints.row(18).transpose(), knee = b.joints.row(4).transpose();
  double v0 = region_volume(b, P0, {16, 18}, elbow), v1 = region_volume(b, P1, {16, 18}, elbow);
  EXPECT_NEAR(v1 / v0, 1.0, 0.08) << "elbow region volume " << v0 << " -> " << v1;
  double k0 = region_volume(b, P0, {1, 4}, knee), k1 = region_volume(b, P1, {1, 4}, knee);
  EXPECT_NEAR(k1 / k0, 1.0, 0.08) << "knee region volume " << k0 << " -> " << k1;
}

TEST(SyntheticModel, MirroredPoseGivesMirroredMesh) {
  const auto& b = model();
  std::vector<Vec3> pose(55), mpose(55);
  uint64_t s = 12345;
  auto rnd = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / 9007199254740992.0 - 0.5;
  };
  for (auto& p : pose) p = Vec3(rnd(), rnd(), rnd()) * 0.8;
  auto mj = mirror_joint;
  for (int j = 0; j < 55; ++j) mpose[mj(j)] = Vec3(pose[j].x(), -pose[j].y(), -pose[j].z());
  Eigen::MatrixXd P = lbs(b, pose, true), M = lbs(b, mpose, true);
  double worst = 0;
  for (int v = 0; v < P.rows(); ++v) {
    int m = b.mirror[v];
    worst = std::max({worst, std::abs(M(m, 0) + P(v, 0)), std::abs(M(m, 1) - P(v, 1)), std::abs(M(m, 2) - P(v, 2))});
  }
  EXPECT_LT(worst, 1e-6);  // |r + 1e-8| in Rodrigues is not exactly mirror invariant
}

}  // namespace
}  // namespace spa::body
