#include "body_test_model.h"

#include <torch/torch.h>

#include <random>

#include "spa/body/parts.h"

namespace spa::test {

namespace {
// Rest offsets of each joint from its parent for the centre and left joints (x > 0 is the body's
// left); the right side is their mirror. Roughly an adult in the T-pose.
struct Offset {
  int joint;
  double x, y, z;
};
const Offset kOffsets[] = {
    {0, 0, 0.9, 0},         {1, 0.09, -0.08, 0},    {3, 0, 0.1, -0.02},    {4, 0.01, -0.38, 0.01},
    {6, 0, 0.13, 0},        {7, 0, -0.4, -0.03},    {9, 0, 0.05, 0.02},    {10, 0.02, -0.05, 0.12},
    {12, 0, 0.21, -0.03},   {13, 0.07, 0.12, -0.01}, {15, 0, 0.09, 0.03},  {16, 0.11, 0.03, -0.01},
    {18, 0.26, 0, 0},       {20, 0.25, 0, 0},       {22, 0, -0.01, 0.02},  {23, 0.03, 0.06, 0.08},
    {25, 0.09, 0, 0.03},    {26, 0.03, 0, 0},       {27, 0.02, 0, 0},      {28, 0.095, 0, 0.01},
    {29, 0.03, 0, 0},       {30, 0.02, 0, 0},       {31, 0.08, 0, -0.04},  {32, 0.02, 0, 0},
    {33, 0.02, 0, 0},       {34, 0.09, 0, -0.015},  {35, 0.03, 0, 0},      {36, 0.02, 0, 0},
    {37, 0.03, -0.01, 0.04}, {38, 0.03, 0, 0.02},   {39, 0.02, 0, 0.01}};
const int kParents[55] = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                          17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                          37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
}  // namespace

TestModel make_test_model(const TestModelOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  const int J = 55;

  // Rest joints: designed offsets with a little seeded jitter, mirrored.
  std::vector<Eigen::Vector3d> joint(J);
  for (const auto& off : kOffsets) {
    Eigen::Vector3d d(off.x, off.y, off.z);
    d += 0.004 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    if (body::mirror_joint(off.joint) == off.joint) d.x() = 0;
    const int p = kParents[off.joint];
    joint[off.joint] = (p < 0 ? Eigen::Vector3d::Zero() : joint[p]) + d;
    const int mj = body::mirror_joint(off.joint);
    if (mj != off.joint) {
      joint[mj] = joint[off.joint];
      joint[mj].x() = -joint[mj].x();
    }
  }

  // Half the vertices (owners: centre and left joints), then their mirrors at index + H.
  struct HalfVertex {
    int owner;
    Eigen::Vector3d pos;
    bool anchor;
  };
  std::vector<HalfVertex> half;
  std::vector<std::array<int64_t, 2>> anchors(J);  // regressor anchors of each joint (full indices later)
  for (const auto& off : kOffsets) {
    const int j = off.joint;
    const bool centre = body::mirror_joint(j) == j;
    const double r = j >= 25 ? 0.008 : (j == 23 ? 0.012 : 0.05);
    // Two regressor anchors J +- d (centre joints: d along x, so the mirror pair averages to J).
    Eigen::Vector3d d = centre ? Eigen::Vector3d(0.3 * r + 0.002, 0, 0)
                               : Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized() * 0.3 * r;
    if (centre) {
      half.push_back({j, joint[j] + d, true});
    } else {
      half.push_back({j, joint[j] + d, true});
      half.push_back({j, joint[j] - d, true});
    }
    for (int k = 0; k < o.points_per_joint; ++k) {
      Eigen::Vector3d q = joint[j] + r * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      if (j == 15) q.y() += 0.05;
      if (centre) q.x() = std::abs(q.x()) + 0.003;
      half.push_back({j, q, false});
    }
  }
  const int64_t H = static_cast<int64_t>(half.size()), V = 2 * H;
  TestModel tm;
  tm.mirror.resize(V);
  for (int64_t i = 0; i < H; ++i) {
    tm.mirror[i] = i + H;
    tm.mirror[i + H] = i;
  }
  const Eigen::Vector3d S(-1, 1, 1);
  auto vt = torch::zeros({V, 3}, torch::kFloat64);
  auto w = torch::zeros({V, J}, torch::kFloat64);
  auto jr = torch::zeros({J, V}, torch::kFloat64);
  std::vector<int> owner(V);
  for (int64_t i = 0; i < H; ++i) {
    const auto& hv = half[i];
    const int j = hv.owner, mj = body::mirror_joint(j);
    owner[i] = j;
    owner[i + H] = mj;
    for (int c = 0; c < 3; ++c) {
      vt[i][c] = hv.pos[c];
      vt[i + H][c] = S[c] * hv.pos[c];
    }
    // Own joint dominates; the rest goes to the parent (the pelvis shares with spine1).
    const double own = 0.6 + 0.35 * uni(rng);
    const int p = kParents[j] < 0 ? 3 : kParents[j];
    const int mp = kParents[mj] < 0 ? 3 : kParents[mj];
    w[i][j] = own;
    w[i][p] = 1 - own;
    w[i + H][mj] = own;
    w[i + H][mp] = 1 - own;
  }
  // Regressor: each joint is the mean of its anchors (centre joints: an anchor and its mirror).
  for (int64_t i = 0; i < V; ++i) {
    const int64_t hi = i < H ? i : i - H;
    if (!half[hi].anchor) continue;
    jr[owner[i]][i] = 0.5;
  }

  // Faces: triangles within each owner group (and landmarks on head triangles).
  std::vector<std::vector<int64_t>> groups(J);
  for (int64_t i = 0; i < V; ++i) groups[owner[i]].push_back(i);
  std::vector<std::array<int64_t, 3>> faces;
  std::vector<int64_t> head_faces;
  for (int j = 0; j < J; ++j)
    for (size_t k = 0; k + 2 < groups[j].size(); ++k) {
      faces.push_back({groups[j][k], groups[j][k + 1], groups[j][k + 2]});
      if (j == 15 || j == 22) head_faces.push_back(static_cast<int64_t>(faces.size()) - 1);
    }
  auto f = torch::zeros({static_cast<int64_t>(faces.size()), 3}, torch::kLong);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int c = 0; c < 3; ++c) f[i][c] = faces[i][c];

  // Expression support: face-rule vertices (head/jaw/eyes owners in front of the head joint) that
  // the regressor does not use, so expression moves neither joints nor anything else.
  const double head_z = joint[15].z();
  std::vector<char> expr_vertex(V, 0);
  for (int64_t i = 0; i < V; ++i) {
    const int64_t hi = i < H ? i : i - H;
    const int j = owner[i];
    if ((j == 15 || j == 22 || j == 23 || j == 24) && !half[hi].anchor && vt[i][2].item<double>() > head_z + 1e-3) {
      expr_vertex[i] = 1;
      tm.expression_vertices.push_back(i);
    }
  }

  const int64_t n = o.components, ns = n >= 400 ? 300 : 10;
  auto sd = torch::zeros({V, 3, n}, torch::kFloat64);
  auto sda = sd.accessor<double, 3>();
  for (int64_t i = 0; i < H; ++i)
    for (int c = 0; c < 3; ++c)
      for (int64_t k = 0; k < n; ++k) {
        const bool expr = k >= ns;
        if (expr && !expr_vertex[i]) continue;
        const double v = (expr ? 0.01 : 0.03) * normal(rng) / (1 + 0.1 * (expr ? k - ns : k));
        sda[i][c][k] = v;
        sda[i + H][c][k] = S[c] * v;
      }
  // Pose correctives with the mirror symmetry P[m(i), c, m(j), a, b] = s_c s_a s_b P[i, c, j, a, b].
  auto pd = torch::zeros({V, 3, 486}, torch::kFloat64);
  auto pda = pd.accessor<double, 3>();
  for (int64_t i = 0; i < H; ++i)
    for (int c = 0; c < 3; ++c)
      for (int j = 1; j < J; ++j)
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) {
            const double v = o.posedirs_scale * normal(rng);
            pda[i][c][(j - 1) * 9 + a * 3 + b] = v;
            pda[i + H][c][(body::mirror_joint(j) - 1) * 9 + a * 3 + b] = S[c] * S[a] * S[b] * v;
          }

  auto kt = torch::zeros({2, J}, torch::kLong);
  for (int j = 0; j < J; ++j) {
    kt[0][j] = static_cast<int64_t>(kParents[j] < 0 ? (o.uint32_root ? 0xFFFFFFFFLL : -1LL) : kParents[j]);
    kt[1][j] = j;
  }
  // Hand PCA: an orthonormal basis for the left hand, mirrored (y, z negated) for the right.
  auto m = torch::zeros({45, 45}, torch::kFloat64);
  for (int a = 0; a < 45; ++a)
    for (int b = 0; b < 45; ++b) m[a][b] = normal(rng);
  auto q = std::get<0>(torch::linalg_qr(m)).t().contiguous();  // rows orthonormal
  auto flip = torch::tensor({1.0, -1.0, -1.0}, torch::kFloat64).repeat({15});
  auto hml = torch::zeros({45}, torch::kFloat64);
  for (int k = 0; k < 45; ++k) hml[k] = 0.15 * normal(rng);

  auto& A = tm.arrays;
  A["v_template"] = vt;
  A["f"] = f;
  A["shapedirs"] = sd;
  A["posedirs"] = pd;
  A["J_regressor"] = jr;
  A["weights"] = w;
  A["kintree_table"] = kt;
  A["hands_componentsl"] = q;
  A["hands_componentsr"] = q * flip;
  A["hands_meanl"] = hml;
  A["hands_meanr"] = hml * flip;
  if (o.landmarks && !head_faces.empty()) {
    const int64_t L = std::min<int64_t>(5, head_faces.size());
    auto li = torch::zeros({L}, torch::kLong);
    auto lb = torch::zeros({L, 3}, torch::kFloat64);
    for (int64_t l = 0; l < L; ++l) {
      li[l] = head_faces[l];
      double a = uni(rng), b = uni(rng), c = uni(rng), s = a + b + c;
      lb[l][0] = a / s;
      lb[l][1] = b / s;
      lb[l][2] = c / s;
    }
    A["lmk_faces_idx"] = li;
    A["lmk_bary_coords"] = lb;
  }
  tm.owner = owner;
  return tm;
}

body::SmplxParams mirror_params(const body::SmplxParams& p) {
  const int64_t B = p.batch();
  auto flip3 = torch::tensor({1.0f, -1.0f, -1.0f});
  auto mirror_aa = [&](const torch::Tensor& t) { return (t.view({B, -1, 3}) * flip3).view({B, -1}); };
  body::SmplxParams m = p;
  m.global_orient = mirror_aa(p.global_orient);
  m.jaw_pose = mirror_aa(p.jaw_pose);
  m.leye_pose = mirror_aa(p.reye_pose);
  m.reye_pose = mirror_aa(p.leye_pose);
  m.left_hand_pose = mirror_aa(p.right_hand_pose);
  m.right_hand_pose = mirror_aa(p.left_hand_pose);
  // body_pose holds joints 1..21; joint j sits at row j - 1.
  auto body = p.body_pose.view({B, 21, 3});
  std::vector<int64_t> src(21);
  for (int j = 1; j <= 21; ++j) src[j - 1] = body::mirror_joint(j) - 1;
  m.body_pose = (body.index_select(1, torch::tensor(src, torch::kLong)) * flip3).reshape({B, 63});
  m.transl = p.transl * torch::tensor({-1.0f, 1.0f, 1.0f});
  return m;
}

body::SmplxParams random_params(int64_t B, int64_t nb, int64_t ne, double pose_std, uint64_t seed, int hand_width) {
  torch::manual_seed(seed);
  body::SmplxParams p = body::SmplxParams::zeros(B, nb, ne);
  p.betas = torch::randn({B, nb});
  p.expression = torch::randn({B, ne});
  for (auto* t : {&p.global_orient, &p.body_pose, &p.jaw_pose, &p.leye_pose, &p.reye_pose}) *t = torch::randn_like(*t) * pose_std;
  p.left_hand_pose = torch::randn({B, hand_width}) * pose_std;
  p.right_hand_pose = torch::randn({B, hand_width}) * pose_std;
  p.transl = torch::randn({B, 3}) * 0.3;
  return p;
}

}  // namespace spa::test
