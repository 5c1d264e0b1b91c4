// Shape, expression and pose-corrective directions of the synthetic body (docs/METHOD.md section 12):
// the first shape components are meaningful (size, girth, leg length, shoulder width, arm length,
// hips, torso length, head size, chest depth, limb girth), the rest small smooth random normal
// fields; expression components act only on the face (exactly zero elsewhere); pose correctives
// are linear in (R_j - I) and so vanish at the rest pose.
#include <algorithm>
#include <cmath>

#include "synthetic_model_internal.h"

namespace spa::synth::bodygen {

namespace {

double sgn(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
double gauss(double x, double s) { return std::exp(-0.5 * (x / s) * (x / s)); }

double mask(const Eigen::MatrixXd& W, int v, std::initializer_list<int> joints) {
  double s = 0;
  for (int j : joints) s += W(v, j);
  return s;
}

// Both sides of a left-side joint list (the mirror joints added).
std::vector<int> both_sides(std::initializer_list<int> left) {
  std::vector<int> out;
  for (int j : left) {
    out.push_back(j);
    if (mirror_joint(j) != j) out.push_back(mirror_joint(j));
  }
  return out;
}
double mask(const Eigen::MatrixXd& W, int v, const std::vector<int>& joints) {
  double s = 0;
  for (int j : joints) s += W(v, j);
  return s;
}

// Smooth random scalar field, symmetric in x (a few random Fourier features of x^2, y, z).
struct RandomField {
  double wx[3], wy[3], wz[3], ph[3], amp[3];
  explicit RandomField(Rng& rng, double freq) {
    for (int q = 0; q < 3; ++q) {
      wx[q] = rng.normal() * freq * 8;
      wy[q] = rng.normal() * freq;
      wz[q] = rng.normal() * freq;
      ph[q] = rng.uniform() * 2 * M_PI;
      amp[q] = rng.normal();
    }
  }
  double operator()(const Vec3& p) const {
    double s = 0;
    for (int q = 0; q < 3; ++q) s += amp[q] * std::cos(wx[q] * p.x() * p.x() + wy[q] * p.y() + wz[q] * p.z() + ph[q]);
    return s / std::sqrt(3.0);
  }
};

// Mirror-symmetrise every column of a [3V, C] direction matrix exactly.
void symmetrise(const FullMesh& m, Eigen::MatrixXd& D) {
  const int V = int(m.V.size());
  Eigen::MatrixXd S = D;
  for (int v = 0; v < V; ++v) {
    int mv = m.mirror[v];
    S.row(3 * v) = 0.5 * (D.row(3 * v) - D.row(3 * mv));
    S.row(3 * v + 1) = 0.5 * (D.row(3 * v + 1) + D.row(3 * mv + 1));
    S.row(3 * v + 2) = 0.5 * (D.row(3 * v + 2) + D.row(3 * mv + 2));
  }
  D.swap(S);
}

}  // namespace

Eigen::MatrixXd shape_directions(const BodyDesign& d, const FullMesh& m, const std::array<Vec3, kJoints>& J,
                                 const Eigen::MatrixXd& W, int nb, int ne, uint64_t seed,
                                 std::vector<int>& face_vertices) {
  const int V = int(m.V.size());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(3 * V, nb + ne);
  const auto N = vertex_normals(m);
  const auto arm = both_sides({16, 18, 20, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39});
  const auto leg = both_sides({1, 4, 7, 10});
  const auto hand = both_sides({20, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39});
  const auto head = std::vector<int>{15, 22, 23, 24};
  const double hip_y = J[1].y(), sole = d.sole_y, neck_y = J[12].y();
  auto set = [&](int c, int v, const Vec3& delta) {
    if (c < nb) D.block<3, 1>(3 * v, c) = delta;
  };
  for (int v = 0; v < V; ++v) {
    const Vec3& p = m.V[v];
    const Vec3& n = N[v];
    const bool eye = m.eyeball[v] >= 0;
    double marm = mask(W, v, arm), mleg = mask(W, v, leg), mhand = mask(W, v, hand), mhead = mask(W, v, head);
    double mtorso = std::max(0.0, 1 - marm - mleg - mhead - W(v, 12));
    Vec3 nn = eye ? Vec3::Zero() : n;  // eyeballs move rigidly with the head
    // 0: overall size (about the soles).
    set(0, v, 0.035 * (p - Vec3(0, sole, 0)));
    // 1: girth / weight, most on the belly and hips.
    set(1, v, nn * (0.006 * (1 - mhand - mhead) + 0.014 * mtorso * gauss(p.y() - 1.02, 0.15) * (0.6 + 0.4 * std::max(0.0, n.z()))));
    // 2: leg length (soles stay on the ground, the body above the hips rises).
    set(2, v, Vec3(0, 0.04 * std::clamp((p.y() - sole) / (hip_y - sole), 0.0, 1.0), 0));
    // 3: shoulder width (arms move out).
    set(3, v, Vec3(0.02 * sgn(p.x()) * (marm + 0.5 * mask(W, v, {13, 14})), 0, 0));
    // 4: arm length.
    set(4, v, Vec3(0.03 * sgn(p.x()) * marm * std::clamp((std::abs(p.x()) - J[16].x()) / (0.86 - J[16].x()), 0.0, 1.0), 0, 0));
    // 5: hip width.
    set(5, v, Vec3(0.15 * p.x() * gauss(p.y() - 0.9, 0.1) * (1 - marm), 0, 0));
    // 6: torso length (everything above the waist rises).
    set(6, v, Vec3(0, 0.03 * std::clamp((p.y() - 1.0) / (neck_y - 1.0), 0.0, 1.0), 0));
    // 7: head size (about the head centre, eyes included).
    set(7, v, 0.08 * (mhead + 0.5 * W(v, 12)) * (p - d.head_centre));
    // 8: chest and belly depth.
    set(8, v, Vec3(0, 0, 0.015 * mtorso * std::max(0.0, n.z()) * gauss(p.y() - 1.15, 0.15)));
    // 9: limb girth.
    set(9, v, nn * 0.007 * (marm - mhand + mleg));
  }
  Rng rng(seed * 7919 + 17);
  for (int c = 10; c < nb; ++c) {
    RandomField fld(rng, 3.0 + 0.05 * c);
    double amp = 0.006 / (1 + 0.03 * (c - 10));
    for (int v = 0; v < V; ++v)
      if (m.eyeball[v] < 0) D.block<3, 1>(3 * v, c) = amp * fld(m.V[v]) * N[v];
  }
  // Expressions: a face mask that is exactly zero off the face.
  face_vertices.clear();
  std::vector<double> M(V, 0);
  for (int v = 0; v < V; ++v) {
    if (m.eyeball[v] >= 0) continue;
    const Vec3& p = m.V[v];
    double mh = W(v, 15) + W(v, 22);
    double mk = mh * smoothstep01((p.z() - 0.015) / 0.03) * smoothstep01((1.668 - p.y()) / 0.02) *
                smoothstep01((p.y() - 1.49) / 0.015) * smoothstep01((0.075 - std::abs(p.x())) / 0.02);
    M[v] = mk;
    if (mk > 0) face_vertices.push_back(v);
  }
  const Vec3 mouth(0, 1.546, 0.095), brow(0.03, 1.655, 0.085), cheek(0.042, 1.585, 0.07), eye(J[23]);
  for (int v = 0; v < V && ne > 0; ++v) {
    if (M[v] == 0) continue;
    const Vec3& p = m.V[v];
    const Vec3& n = N[v];
    double ax = std::abs(p.x()), sx = sgn(p.x());
    Vec3 e[10];
    double g_mouth = gauss((p - mouth).norm(), 0.018);
    double g_corner = gauss(ax - 0.021, 0.008) * gauss(p.y() - mouth.y(), 0.008) * gauss(p.z() - 0.085, 0.02);
    double g_brow = gauss(ax - brow.x(), 0.02) * gauss(p.y() - brow.y(), 0.008);
    double g_cheek = gauss(ax - cheek.x(), 0.015) * gauss(p.y() - cheek.y(), 0.015);
    double g_lid = gauss(ax - eye.x(), 0.012) * gauss(p.y() - (eye.y() + 0.008), 0.005);
    double g_lips = gauss(ax, 0.02) * gauss(p.y() - mouth.y(), 0.01) * smoothstep01((p.z() - 0.07) / 0.015);
    double below = smoothstep01((mouth.y() + 0.003 - p.y()) / 0.025);
    e[0] = Vec3(0, -0.010 * below, -0.002 * below);                          // mouth open
    e[1] = Vec3(0.004 * sx, 0.005, -0.003) * g_corner;                       // smile
    e[2] = Vec3(0, 0.005, 0.001) * g_brow;                                   // brows up
    e[3] = Vec3(-0.2 * p.x(), 0, 0.006) * g_lips;                            // pucker
    e[4] = n * 0.005 * g_cheek;                                              // cheeks puff
    e[5] = Vec3(0, -0.004, 0) * g_lid;                                       // eyes close
    e[6] = Vec3(0.006 * sx, 0, -0.002) * g_mouth;                            // mouth wide
    e[7] = Vec3(-0.003 * sx, -0.003, 0.001) * g_brow;                        // frown
    e[8] = Vec3(0, 0.003, 0) * gauss(ax, 0.015) * gauss(p.y() - 1.6, 0.012); // nose wrinkle
    e[9] = Vec3(0, 0, -0.003) * g_lips;                                      // lips pressed
    for (int c = 0; c < std::min(ne, 10); ++c) D.block<3, 1>(3 * v, nb + c) = M[v] * e[c];
  }
  for (int c = 10; c < ne; ++c) {
    RandomField fld(rng, 25.0 + 0.2 * c);
    double amp = 0.003 / (1 + 0.03 * (c - 10));
    for (int v = 0; v < V; ++v)
      if (M[v] > 0) D.block<3, 1>(3 * v, nb + c) = amp * M[v] * fld(m.V[v]) * N[v];
  }
  symmetrise(m, D);
  return D;
}

Eigen::MatrixXd pose_directions(const BodyDesign& d, const FullMesh& m, const std::array<Vec3, kJoints>& J,
                                const Eigen::MatrixXd& W, uint64_t seed) {
  const int V = int(m.V.size());
  const auto& parents = smplx_parents();
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(3 * V, 9 * (kJoints - 1));
  const auto N = vertex_normals(m);
  // Bulge (outwards, in the blend band of the joint) proportional to 1 - cos(angle) =
  // -(trace(R) - 3) / 2: restores the volume linear blend skinning loses in a bend.
  std::array<double, kJoints> amp;
  amp.fill(0.0015);
  for (int j : {4, 5}) amp[j] = 0.010;                 // knees
  for (int j : {18, 19}) amp[j] = 0.007;               // elbows
  for (int j : {1, 2}) amp[j] = 0.008;                 // hips
  for (int j : {16, 17}) amp[j] = 0.006;               // shoulders
  for (int j : {3, 6, 9}) amp[j] = 0.008;              // spine
  for (int j : {12, 15}) amp[j] = 0.005;               // neck, head
  for (int j : {7, 8, 13, 14}) amp[j] = 0.005;         // ankles, collars
  for (int j : {20, 21}) amp[j] = 0.002;               // wrists
  for (int j : {22, 23, 24}) amp[j] = 0.0;             // jaw, eyes: rigid
  // A small seed-dependent modulation per joint pair (equal for mirror joints: symmetry).
  Rng rng(seed * 104729 + 3);
  std::array<double, kJoints> mods;
  for (int j = 0; j < kJoints; ++j) mods[j] = 1.0 + 0.1 * (rng.uniform() - 0.5);
  for (int j = 1; j < kJoints; ++j) {
    const int par = parents[j];
    double mod = mods[std::min(j, mirror_joint(j))];
    for (int v = 0; v < V; ++v) {
      if (m.eyeball[v] >= 0) continue;
      double band = 4 * W(v, j) * W(v, par);
      if (band <= 0) continue;
      Vec3 delta = -0.5 * amp[j] * mod * band * N[v];
      for (int r = 0; r < 3; ++r) P.block<3, 1>(3 * v, 9 * (j - 1) + 4 * r) = delta;
    }
  }
  // Mirror symmetric by construction: the trace is mirror invariant and the bands mirror.
  (void)d;
  return P;
}

}  // namespace spa::synth::bodygen
