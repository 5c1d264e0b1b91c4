// Hand pose space and face landmarks of the synthetic body.
// Hands: the mean is a relaxed curl (flexion towards the palm, palm down: about -z for the left
// hand, +z for the right); the PCA basis is orthonormal, its first rows are a grasp, a spread and
// a thumb opposition, the rest random (Gram-Schmidt). The right hand is the mirror image (y and z
// of every axis-angle negated, docs/METHOD.md section 12). Landmarks: the 51 iBUG-68 points without the jaw
// contour, placed on the implicit face and attached to the nearest triangle.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "synthetic_model_internal.h"

namespace spa::synth::bodygen {

namespace {

Eigen::VectorXd mirror_hand(const Eigen::VectorXd& v) {
  Eigen::VectorXd m = v;
  for (int i = 0; i < 15; ++i) m[3 * i + 1] = -v[3 * i + 1], m[3 * i + 2] = -v[3 * i + 2];
  return m;
}

}  // namespace

void hand_pca(const std::array<Vec3, kJoints>& J, uint64_t seed, Eigen::MatrixXd& comp_l, Eigen::MatrixXd& comp_r,
              Eigen::VectorXd& mean_l, Eigen::VectorXd& mean_r) {
  // Hand joint k (0..14) = SMPL-X joint 25 + k: index, middle, pinky, ring (3 each), thumb.
  mean_l = Eigen::VectorXd::Zero(45);
  const double curl[3] = {0.16, 0.26, 0.14};
  const double finger_extra[4] = {0.0, 0.04, 0.12, 0.08};  // index, middle, pinky, ring
  for (int f = 0; f < 4; ++f)
    for (int s = 0; s < 3; ++s) mean_l[3 * (3 * f + s) + 2] = -(curl[s] + finger_extra[f]);
  // Thumb: flex towards the palm about (thumb direction) x (palm normal -y).
  const double thumb_curl[3] = {0.18, 0.14, 0.10};
  for (int s = 0; s < 3; ++s) {
    Vec3 dir = (s < 2 ? J[38 + s] - J[37 + s] : J[39] - J[38]).normalized();
    Vec3 axis = dir.cross(Vec3(0, -1, 0)).normalized();
    mean_l.segment<3>(3 * (12 + s)) = thumb_curl[s] * axis;
  }
  mean_r = mirror_hand(mean_l);
  Eigen::MatrixXd B(45, 45);
  // Grasp: the curl direction of every joint.
  B.row(0) = mean_l.normalized().transpose();
  // Spread: fingers fan about the palm normal (y), index and pinky most.
  Eigen::VectorXd spread = Eigen::VectorXd::Zero(45);
  const double fan[4] = {1.0, 0.2, -1.0, -0.5};
  for (int f = 0; f < 4; ++f) spread[3 * (3 * f) + 1] = fan[f];
  spread[3 * 12 + 1] = 0.8;
  B.row(1) = spread.normalized().transpose();
  // Thumb opposition: the thumb joints about the palm's long axis (x) and y.
  Eigen::VectorXd opp = Eigen::VectorXd::Zero(45);
  for (int s = 0; s < 3; ++s) opp[3 * (12 + s)] = 1.0 - 0.3 * s, opp[3 * (12 + s) + 1] = -0.5;
  B.row(2) = opp.normalized().transpose();
  Rng rng(seed * 31337 + 5);
  for (int r = 3; r < 45; ++r)
    for (int c = 0; c < 45; ++c) B(r, c) = rng.normal();
  // Modified Gram-Schmidt on the rows (twice, for orthonormality to machine precision).
  for (int pass = 0; pass < 2; ++pass)
    for (int r = 0; r < 45; ++r) {
      for (int q = 0; q < r; ++q) B.row(r) -= B.row(r).dot(B.row(q)) * B.row(q);
      double n = B.row(r).norm();
      SPA_CHECK(n > 1e-8, "synthetic model: degenerate hand basis row {}", r);
      B.row(r) /= n;
    }
  comp_l = B;
  comp_r = B;
  for (int r = 0; r < 45; ++r) comp_r.row(r) = mirror_hand(B.row(r).transpose()).transpose();
}

namespace {

// Closest point on triangle (a, b, c) to p, as barycentric coordinates (Ericson, RTCD 5.1.5).
Vec3 closest_bary(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3 ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  Vec3 bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  Vec3 cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  double denom = 1.0 / (va + vb + vc);
  double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

// First crossing of the implicit surface along a ray from `from` towards `dir`.
Vec3 march(const BodyDesign& d, const Vec3& from, const Vec3& dir) {
  Vec3 u = dir.normalized();
  double t = 0, step = 0.001;
  double f0 = body_field(d, from);
  for (int i = 0; i < 600; ++i) {
    double f1 = body_field(d, from + (t + step) * u);
    if ((f0 > 0) != (f1 > 0)) {
      double lo = t, hi = t + step;
      for (int k = 0; k < 40; ++k) {
        double mid = 0.5 * (lo + hi);
        if ((body_field(d, from + mid * u) > 0) == (f0 > 0)) lo = mid; else hi = mid;
      }
      return from + 0.5 * (lo + hi) * u;
    }
    t += step;
    f0 = f1;
  }
  return from + t * u;
}

void attach(const FullMesh& m, const std::vector<int>& tris, const Vec3& p, int64_t& face, Vec3& bary) {
  double best = 1e18;
  for (int f : tris) {
    const auto& F = m.F[f];
    Vec3 b = closest_bary(p, m.V[F[0]], m.V[F[1]], m.V[F[2]]);
    Vec3 q = b[0] * m.V[F[0]] + b[1] * m.V[F[1]] + b[2] * m.V[F[2]];
    double dd = (q - p).squaredNorm();
    if (dd < best) best = dd, face = f, bary = b;
  }
}

}  // namespace

void face_landmarks(const BodyDesign& d, const FullMesh& m, std::vector<int64_t>& faces, std::vector<Vec3>& bary,
                    std::vector<int64_t>& dyn_faces, std::vector<Vec3>& dyn_bary) {
  std::vector<int> head_tris;
  for (size_t f = 0; f < m.F.size(); ++f) {
    const auto& F = m.F[f];
    if (m.eyeball[F[0]] >= 0) continue;
    if ((m.V[F[0]] + m.V[F[1]] + m.V[F[2]]).y() / 3 > 1.45) head_tris.push_back(int(f));
  }
  // (x, y) of the landmarks seen from the front (subject's right = -x first, as iBUG orders).
  std::vector<std::array<double, 2>> xy;
  const double by = 1.652, ey = 1.632, ex = 0.032, ny = 1.59, my = 1.546;
  for (int i = 0; i < 5; ++i) xy.push_back({-0.056 + 0.01 * i, by + 0.004 * std::sin(M_PI * (i + 0.5) / 5)});
  for (int i = 0; i < 5; ++i) xy.push_back({0.016 + 0.01 * i, by + 0.004 * std::sin(M_PI * (4.5 - i) / 5)});
  for (int i = 0; i < 4; ++i) xy.push_back({0.0, 1.638 - 0.011 * i});
  for (int i = 0; i < 5; ++i) xy.push_back({-0.012 + 0.006 * i, ny - 0.002 * (i == 2 ? 1 : 0)});
  for (int side : {-1, 1}) {
    // outer/inner corner, two upper, two lower (iBUG: 36..41 right eye, 42..47 left eye)
    double cx = side * ex;
    std::array<double, 2> pts[6] = {{cx + side * -0.013, ey}, {cx + side * -0.005, ey + 0.005}, {cx + side * 0.005, ey + 0.005},
                                    {cx + side * 0.013, ey},  {cx + side * 0.005, ey - 0.004}, {cx + side * -0.005, ey - 0.004}};
    if (side < 0) {
      for (auto& q : pts) q[0] = cx + (cx - q[0]);  // outer corner first on the right eye
    }
    for (auto& q : pts) xy.push_back(q);
  }
  // Mouth: outer 12 (48..59) and inner 8 (60..67).
  for (int i = 0; i < 12; ++i) {
    double a = M_PI - 2 * M_PI * i / 12;
    xy.push_back({0.022 * std::cos(a), my + (i <= 6 ? 0.006 : 0.007) * std::sin(a)});
  }
  for (int i = 0; i < 8; ++i) {
    double a = M_PI - 2 * M_PI * i / 8;
    xy.push_back({0.014 * std::cos(a), my + 0.0015 * std::sin(a)});
  }
  SPA_CHECK(xy.size() == 51, "synthetic model: {} landmarks, expected 51", xy.size());
  faces.resize(51);
  bary.resize(51);
  for (int i = 0; i < 51; ++i) {
    Vec3 p = march(d, Vec3(xy[i][0], xy[i][1], 0.25), Vec3(0, 0, -1));
    attach(m, head_tris, p, faces[i], bary[i]);
  }
  // Dynamic contour: 79 yaw bins (-39..39 degrees) x 17 points from the right ear over the chin
  // to the left ear; the visible contour shifts with the head's yaw.
  dyn_faces.resize(79 * 17);
  dyn_bary.resize(79 * 17);
  const Vec3 c(0, 1.565, 0.0);
  for (int b = 0; b < 79; ++b) {
    double yaw = (b - 39) * M_PI / 180;
    for (int i = 0; i < 17; ++i) {
      double phi = -M_PI / 2 + M_PI * i / 16 + 0.35 * yaw;
      double y = 1.505 + 0.055 * std::pow(std::abs(std::sin(phi)), 1.5);
      Vec3 from(0.2 * std::sin(phi), y, 0.02 + 0.2 * std::cos(phi));
      Vec3 p = march(d, from, Vec3(0, y, 0.02) - from);
      attach(m, head_tris, p, dyn_faces[b * 17 + i], dyn_bary[b * 17 + i]);
    }
  }
}

}  // namespace spa::synth::bodygen
