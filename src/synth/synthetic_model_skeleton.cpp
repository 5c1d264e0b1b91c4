// Skeleton and proportions of the synthetic body, and its implicit surface: a smooth union of
// rounded cones, ellipsoids and rounded boxes attached to bones (docs/METHOD.md section 12: height ~1.7 m,
// thigh ~0.37 m, shin ~0.41 m, upper arm ~0.27 m, forearm ~0.25 m, fingertips near |x| = 0.85 m).
// Designed standing on y = 0; build_synthetic_body shifts the result down afterwards.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "synthetic_model_internal.h"

namespace spa::synth::bodygen {

const std::vector<int>& smplx_parents() {
  static const std::vector<int> p = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                                     17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                                     37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
  return p;
}

double Rng::normal() {
  double u1 = std::max(uniform(), 1e-300), u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

namespace {

// Polynomial smooth minimum (radius k); k = 0 is the hard minimum.
double smin(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

Vec3 mirror_x(const Vec3& p) { return Vec3(-p.x(), p.y(), p.z()); }

// Frame whose first column is `axis`, second as close to `up` as possible.
Mat3 frame_from(const Vec3& axis, const Vec3& up) {
  Vec3 x = axis.normalized();
  Vec3 y = (up - up.dot(x) * x).normalized();
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  return R;
}

}  // namespace

double Primitive::eval(const Vec3& p) const {
  switch (kind) {
    case PrimKind::RoundCone: {
      Vec3 ba = b - a;
      double l2 = ba.squaredNorm();
      double t = std::clamp((p - a).dot(ba) / l2, 0.0, 1.0);
      Vec3 q = p - (a + t * ba);
      if (flat != 1.0) {
        // Flatten the cross-section along world y (palms-down forearm and fingers).
        Vec3 u = ba / std::sqrt(l2);
        Vec3 ny = Vec3::UnitY() - u.y() * u;
        double nn = ny.norm();
        if (nn > 1e-9) {
          ny /= nn;
          double c = q.dot(ny);
          q += (c / flat - c) * ny;
        }
      }
      return q.norm() - (ra + t * (rb - ra));
    }
    case PrimKind::Ellipsoid: {
      Vec3 q = R.transpose() * (p - a);
      double k0 = (q.array() / radii.array()).matrix().norm();
      double k1 = (q.array() / (radii.array() * radii.array())).matrix().norm();
      if (k1 < 1e-12) return -radii.minCoeff();
      return k0 * (k0 - 1.0) / k1;
    }
    case PrimKind::RoundBox: {
      Vec3 q = (R.transpose() * (p - a)).cwiseAbs() - radii;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - ra;
    }
  }
  return 1e9;
}

void Primitive::update_bound() {
  switch (kind) {
    case PrimKind::RoundCone:
      bound_c = 0.5 * (a + b);
      bound_r = 0.5 * (b - a).norm() + std::max(ra, rb) / std::min(flat, 1.0);
      break;
    case PrimKind::Ellipsoid:
      bound_c = a;
      bound_r = radii.maxCoeff();
      break;
    case PrimKind::RoundBox:
      bound_c = a;
      bound_r = radii.norm() + ra;
      break;
  }
}

Primitive Primitive::mirrored() const {
  Primitive m = *this;
  m.a = mirror_x(a);
  m.b = mirror_x(b);
  m.bone_a = mirror_x(bone_a);
  m.bone_b = mirror_x(bone_b);
  Mat3 M = Vec3(-1, 1, 1).asDiagonal();
  m.R = M * R;
  m.R.col(2) = m.R.col(0).cross(m.R.col(1));  // keep right-handed (axes are symmetric shapes)
  m.side = -side;
  m.joint = mirror_joint(joint);
  m.tail = tail >= 0 ? mirror_joint(tail) : -1;
  m.update_bound();
  return m;
}

namespace {

struct Designer {
  BodyDesign d;
  std::array<Vec3, kJoints>& J = d.joints;

  Primitive& add(Primitive p) {
    p.update_bound();
    d.prims.push_back(p);
    if (p.side != 0) d.prims.push_back(p.mirrored());
    return d.prims.back();
  }
  Primitive cone(Vec3 a, Vec3 b, double ra, double rb, int group, int side, int joint, int tail, double k) {
    Primitive p;
    p.kind = PrimKind::RoundCone;
    p.a = a, p.b = b, p.ra = ra, p.rb = rb, p.group = group, p.side = side, p.joint = joint, p.tail = tail, p.k = k;
    p.bone_a = J[joint];
    p.bone_b = tail >= 0 ? J[tail] : b;
    return p;
  }
  Primitive ellipsoid(Vec3 c, Vec3 r, const Mat3& R, int group, int side, int joint, double k) {
    Primitive p;
    p.kind = PrimKind::Ellipsoid;
    p.a = c, p.radii = r, p.R = R, p.group = group, p.side = side, p.joint = joint, p.k = k;
    p.bone_a = J[joint];
    p.bone_b = J[joint] + Vec3(0, 0.1, 0);
    return p;
  }
  Primitive box(Vec3 c, Vec3 half, double round, const Mat3& R, int group, int side, int joint, double k) {
    Primitive p;
    p.kind = PrimKind::RoundBox;
    p.a = c, p.radii = half, p.ra = round, p.R = R, p.group = group, p.side = side, p.joint = joint, p.k = k;
    p.bone_a = J[joint];
    p.bone_b = J[joint] + Vec3(0, 0.1, 0);
    return p;
  }
  static Primitive& bone(Primitive& p, Vec3 a, Vec3 b, int tail, double band_a, double band_b) {
    p.bone_a = a, p.bone_b = b, p.tail = tail, p.band_a = band_a, p.band_b = band_b;
    return p;
  }
};

struct FingerSpec {
  int first_joint;
  Vec3 base;
  double angle_deg;
  double len[3];
  double radius;
};

}  // namespace

BodyDesign make_design() {
  Designer g;
  auto& J = g.J;
  const Mat3 I = Mat3::Identity();
  // ---- skeleton (left side; right = mirror) -------------------------------------------------
  J[0] = Vec3(0, 0.95, 0);
  J[1] = Vec3(0.085, 0.875, 0.0);
  J[3] = Vec3(0, 1.06, -0.01);
  J[4] = Vec3(0.092, 0.505, 0.005);
  J[6] = Vec3(0, 1.18, -0.005);
  J[7] = Vec3(0.097, 0.095, -0.02);
  J[9] = Vec3(0, 1.265, 0.0);
  J[10] = Vec3(0.10, 0.022, 0.10);
  J[12] = Vec3(0, 1.465, -0.015);
  J[13] = Vec3(0.075, 1.405, -0.01);
  J[15] = Vec3(0, 1.56, 0.0);
  J[16] = Vec3(0.185, 1.42, -0.015);
  J[18] = Vec3(0.455, 1.42, -0.02);
  J[20] = Vec3(0.705, 1.42, -0.015);
  J[22] = Vec3(0, 1.565, 0.015);
  J[23] = Vec3(0.032, 1.632, 0.062);
  // Fingers in SMPL-X order: index, middle, pinky, ring (then thumb). Palm down, fingers along +x,
  // thumb towards +z; a slight fan keeps the fingers apart (separate surfaces, no webbing).
  const double fy = 1.418;
  const FingerSpec fingers[4] = {{25, Vec3(0.778, fy, 0.024), 9.0, {0.037, 0.022, 0.017}, 0.0084},
                                 {28, Vec3(0.782, fy + 0.001, 0.0035), 2.0, {0.039, 0.024, 0.018}, 0.0087},
                                 {31, Vec3(0.768, fy - 0.002, -0.0345), -13.0, {0.030, 0.018, 0.015}, 0.0071},
                                 {34, Vec3(0.778, fy, -0.0155), -5.5, {0.037, 0.023, 0.017}, 0.0082}};
  std::vector<Vec3> finger_tips;
  for (const auto& f : fingers) {
    double a = f.angle_deg * M_PI / 180;
    Vec3 dir(std::cos(a), -0.04, std::sin(a));
    dir.normalize();
    Vec3 p = f.base;
    for (int s = 0; s < 3; ++s) {
      J[f.first_joint + s] = p;
      p = p + f.len[s] * dir;
    }
    finger_tips.push_back(p);
  }
  J[37] = Vec3(0.722, 1.404, 0.021);
  Vec3 td1 = Vec3(0.50, -0.16, 0.85).normalized(), td2 = Vec3(0.66, -0.16, 0.73).normalized();
  J[38] = J[37] + 0.040 * td1;
  J[39] = J[38] + 0.031 * td2;
  Vec3 thumb_tip = J[39] + 0.024 * td2;
  for (int j = 0; j < kJoints; ++j) {
    int m = mirror_joint(j);
    if (m != j && (j == 1 || j == 4 || j == 7 || j == 10 || j == 13 || j == 16 || j == 18 || j == 20 || j == 23 ||
                   (j >= 25 && j < 40)))
      J[m] = mirror_x(J[j]);
  }
  g.d.sole_y = 0.0;
  g.d.head_centre = Vec3(0, 1.61, 0.0);

  // ---- torso (centre group) -----------------------------------------------------------------
  {
    auto p = g.ellipsoid(Vec3(0, 0.925, -0.005), Vec3(0.158, 0.115, 0.105), I, kTorso, 0, 0, 0);
    Designer::bone(p, J[0], J[3], 3, 0.0, 0.06).tau = 0.05;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.065, 0.0), Vec3(0.138, 0.12, 0.1), I, kTorso, 0, 3, 0.08);
    Designer::bone(p, J[3], J[6], 6, 0.06, 0.05).tau = 0.05;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.19, -0.002), Vec3(0.148, 0.12, 0.103), I, kTorso, 0, 6, 0.08);
    Designer::bone(p, J[6], J[9], 9, 0.05, 0.04).tau = 0.05;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.325, -0.008), Vec3(0.163, 0.125, 0.108), I, kTorso, 0, 9, 0.06);
    Designer::bone(p, J[9], J[12], 12, 0.04, 0.05).tau = 0.05;
    g.add(p);
    // Chest muscles and shoulder girdle (trapezius along the collar bone).
    p = g.ellipsoid(Vec3(0.062, 1.31, 0.058), Vec3(0.066, 0.05, 0.045), I, kTorso, 1, 9, 0.035);
    Designer::bone(p, J[9], J[12], -1, 0.04, 0.0).tau = 0.03;
    g.add(p);
    p = g.cone(Vec3(0.03, 1.455, -0.02), Vec3(0.165, 1.44, -0.018), 0.052, 0.048, kTorso, 1, 13, 16, 0.04);
    Designer::bone(p, J[13], J[16], 16, 0.05, 0.04).tau = 0.04;
    g.add(p);
  }
  // ---- neck and head (centre group) ---------------------------------------------------------
  {
    auto p = g.cone(Vec3(0, 1.42, -0.012), Vec3(0, 1.575, -0.012), 0.058, 0.052, kHead, 0, 12, 15, 0);
    Designer::bone(p, J[12], J[15], 15, 0.035, 0.03).tau = 0.02;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.612, -0.012), Vec3(0.074, 0.09, 0.097), I, kHead, 0, 15, 0.03);
    Designer::bone(p, J[15], J[15] + Vec3(0, 0.1, 0), -1, 0.03, 0).tau = 0.02;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.592, 0.038), Vec3(0.062, 0.048, 0.062), I, kHead, 0, 15, 0.02);
    Designer::bone(p, J[15], J[15] + Vec3(0, 0.1, 0), -1, 0.03, 0).tau = 0.01;
    g.add(p);
    // Jaw and chin move with the jaw joint (opening the mouth); the upper lip stays with the head.
    Mat3 Rj = frame_from(Vec3(0, -0.55, 0.83), Vec3(0, 0.83, 0.55));
    p = g.ellipsoid(Vec3(0, 1.535, 0.042), Vec3(0.045, 0.052, 0.055), Rj, kHead, 0, 22, 0.025);
    Designer::bone(p, J[22], Vec3(0, 1.50, 0.07), -1, 0.02, 0).tau = 0.006;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.553, 0.088), Vec3(0.021, 0.0065, 0.011), I, kHead, 0, 15, 0.006);
    Designer::bone(p, J[15], J[15] + Vec3(0, 0.1, 0), -1, 0.0, 0).tau = 0.003;
    g.add(p);
    p = g.ellipsoid(Vec3(0, 1.538, 0.085), Vec3(0.019, 0.0065, 0.011), I, kHead, 0, 22, 0.006);
    Designer::bone(p, J[22], Vec3(0, 1.50, 0.07), -1, 0.0, 0).tau = 0.003;
    g.add(p);
    p = g.cone(Vec3(0, 1.628, 0.083), Vec3(0, 1.588, 0.104), 0.007, 0.0105, kHead, 0, 15, -1, 0.01);
    Designer::bone(p, J[15], J[15] + Vec3(0, 0.1, 0), -1, 0.0, 0).tau = 0.01;
    g.add(p);
    p = g.ellipsoid(Vec3(0.074, 1.612, -0.008), Vec3(0.011, 0.03, 0.017), I, kHead, 1, 15, 0.006);
    Designer::bone(p, J[15], J[15] + Vec3(0, 0.1, 0), -1, 0.0, 0).tau = 0.01;
    g.add(p);
    // Eye sockets (subtracted) and eyeballs (separate spheres).
    p = g.ellipsoid(J[23] + Vec3(0, 0.0, 0.009), Vec3(0.0165, 0.0125, 0.013), I, kHead, 1, 15, 0.006);
    p.subtract = true;
    g.add(p);
    g.d.eyes.push_back({J[23], 0.0118, 23});
    g.d.eyes.push_back({mirror_x(J[23]), 0.0118, 24});
  }
  // ---- arm (side group) ----------------------------------------------------------------------
  {
    auto p = g.ellipsoid(J[16] + Vec3(0.005, 0.008, 0), Vec3(0.062, 0.056, 0.057), I, kArm, 1, 16, 0);
    Designer::bone(p, J[16], J[18], 18, 0.05, 0.06).tau = 0.03;
    g.add(p);
    p = g.cone(J[16], J[18], 0.046, 0.037, kArm, 1, 16, 18, 0.03);
    Designer::bone(p, J[16], J[18], 18, 0.05, 0.06).tau = 0.03;
    g.add(p);
    p = g.cone(J[18], J[20], 0.039, 0.028, kArm, 1, 18, 20, 0.02);
    p.flat = 0.8;
    Designer::bone(p, J[18], J[20], 20, 0.06, 0.045).tau = 0.03;
    g.add(p);
  }
  // ---- hand: palm + thumb (palm group), fingers (hard union, fingers group) --------------------
  {
    auto p = g.box(Vec3(0.7425, 1.4155, -0.004), Vec3(0.028, 0.005, 0.031), 0.0125, I, kPalm, 1, 20, 0);
    Designer::bone(p, J[20], J[28], -1, 0.045, 0).tau = 0.01;
    g.add(p);
    p = g.ellipsoid(Vec3(0.733, 1.402, 0.026), Vec3(0.026, 0.012, 0.017), frame_from(td1, Vec3::UnitY()), kPalm, 1, 37,
                    0.012);
    Designer::bone(p, J[37], J[38], 38, 0.02, 0.015).tau = 0.006;
    g.add(p);
    const double tr[4] = {0.0115, 0.0102, 0.0093, 0.0083};
    const Vec3 tp[4] = {J[37], J[38], J[39], thumb_tip};
    for (int s = 0; s < 3; ++s) {
      p = g.cone(tp[s], tp[s + 1], tr[s], tr[s + 1], kPalm, 1, 37 + s, s < 2 ? 38 + s : -1, s == 0 ? 0.01 : 0.0);
      p.flat = 0.9;
      Designer::bone(p, tp[s], tp[s + 1], s < 2 ? 38 + s : -1, s == 0 ? 0.02 : 0.011, 0.011).tau = 0.004;
      g.add(p);
    }
    for (int fi = 0; fi < 4; ++fi) {
      const auto& f = fingers[fi];
      Vec3 pts[4] = {J[f.first_joint], J[f.first_joint + 1], J[f.first_joint + 2], finger_tips[fi]};
      const double rs[4] = {1.0, 0.93, 0.86, 0.78};
      for (int s = 0; s < 3; ++s) {
        p = g.cone(pts[s], pts[s + 1], f.radius * rs[s], f.radius * rs[s + 1], kFingers, 1, f.first_joint + s,
                   s < 2 ? f.first_joint + s + 1 : -1, 0);
        p.flat = 0.88;
        Designer::bone(p, pts[s], pts[s + 1], s < 2 ? f.first_joint + s + 1 : -1, s == 0 ? 0.012 : 0.008, 0.008).tau =
            0.003;
        g.add(p);
      }
    }
  }
  // ---- leg (side group) ----------------------------------------------------------------------
  {
    auto p = g.ellipsoid(Vec3(0.072, 0.905, -0.052), Vec3(0.074, 0.088, 0.068), I, kLeg, 1, 1, 0);
    Designer::bone(p, J[1], J[4], 4, 0.07, 0.08).tau = 0.03;
    g.add(p);
    p = g.cone(J[1] + Vec3(0.004, 0.02, 0), J[4], 0.074, 0.049, kLeg, 1, 1, 4, 0.04);
    Designer::bone(p, J[1], J[4], 4, 0.07, 0.07).tau = 0.025;
    g.add(p);
    p = g.ellipsoid(Vec3(0.095, 0.37, -0.022), Vec3(0.043, 0.1, 0.044), I, kLeg, 1, 4, 0.03);
    Designer::bone(p, J[4], J[7], 7, 0.07, 0.05).tau = 0.02;
    g.add(p);
    p = g.cone(J[4], J[7], 0.049, 0.031, kLeg, 1, 4, 7, 0.03);
    Designer::bone(p, J[4], J[7], 7, 0.07, 0.05).tau = 0.02;
    g.add(p);
    p = g.box(Vec3(0.1, 0.043, 0.028), Vec3(0.024, 0.017, 0.068), 0.024, I, kLeg, 1, 7, 0.03);
    Designer::bone(p, J[7], J[10], 10, 0.05, 0.03).tau = 0.02;
    p.parent_axis = true;  // the heel follows the ankle, not the shin
    g.add(p);
    p = g.box(Vec3(0.103, 0.021, 0.152), Vec3(0.03, 0.009, 0.026), 0.012, I, kLeg, 1, 10, 0.015);
    Designer::bone(p, J[10], J[10] + Vec3(0, 0, 0.08), -1, 0.03, 0).tau = 0.015;
    g.add(p);
  }
  return g.d;
}

namespace {
struct GroupValues {
  double center_torso = 1e9, head = 1e9, socket = 1e9;
  double side[2][kNumGroups];
};
}  // namespace

void primitive_values(const BodyDesign& d, const Vec3& p, std::vector<double>& out) {
  out.resize(d.prims.size());
  for (size_t i = 0; i < d.prims.size(); ++i) out[i] = d.prims[i].eval(p);
}

namespace {
// A lower bound of the primitive's value far away (it cannot affect unions near the surface,
// since every smooth-union radius is below kCull), the exact value nearby.
constexpr double kCull = 0.09;
inline double eval_culled(const Primitive& q, const Vec3& p) {
  double d2 = (p - q.bound_c).squaredNorm(), r = q.bound_r + kCull;
  if (d2 > r * r) return std::sqrt(d2) - q.bound_r;
  return q.eval(p);
}
}  // namespace

double body_field(const BodyDesign& d, const Vec3& p) {
  double gv[3][kNumGroups];  // [centre, left, right][group]
  bool have[3][kNumGroups] = {};
  double socket = 1e9;
  const auto& P = d.prims;
  for (size_t i = 0; i < P.size(); ++i) {
    const Primitive& q = P[i];
    bool centre = q.group == kTorso || q.group == kHead;
    double v;
    int slot;
    if (centre) {
      if (q.side < 0) continue;  // handled with its left twin (hard min keeps the union symmetric)
      v = eval_culled(q, p);
      if (q.side > 0) v = std::min(v, eval_culled(P[i + 1], p));
      slot = 0;
    } else {
      v = eval_culled(q, p);
      slot = q.side > 0 ? 1 : 2;
    }
    if (q.subtract) {
      socket = std::min(socket, v);
      continue;
    }
    double& g = gv[slot][q.group];
    if (!have[slot][q.group]) {
      g = v;
      have[slot][q.group] = true;
    } else {
      g = smin(g, v, q.k);
    }
  }
  double head = smax(gv[0][kHead], -socket, 0.004);
  double centre = smin(gv[0][kTorso], head, 0.03);
  double limb[3], leg[3];
  for (int s = 1; s <= 2; ++s) {
    double hand = smin(gv[s][kPalm], gv[s][kFingers], 0.006);
    limb[s] = smin(gv[s][kArm], hand, 0.025);
    leg[s] = gv[s][kLeg];
  }
  double f = smin(centre, std::min(limb[1], limb[2]), 0.03);
  return smin(f, std::min(leg[1], leg[2]), 0.045);
}

Vec3 body_gradient(const BodyDesign& d, const Vec3& p, double h) {
  Vec3 g;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = p, b = p;
    a[k] += h;
    b[k] -= h;
    g[k] = (body_field(d, a) - body_field(d, b)) / (2 * h);
  }
  return g;
}

double target_edge(const BodyDesign& d, const Vec3& p, double s) {
  double ax = std::abs(p.x());
  double e = 0.021;
  // Feet and lower legs a little finer.
  e = e + (0.012 - e) * (1 - smoothstep01((p.y() - 0.08) / 0.12));
  // Head and neck, finer still on the face.
  double head = smoothstep01((p.y() - 1.43) / 0.06) * (1 - smoothstep01((ax - 0.12) / 0.05));
  double face = head * smoothstep01((p.z() - 0.0) / 0.04) * smoothstep01((p.y() - 1.48) / 0.03);
  e = e + (0.011 - e) * head;
  e = e + (0.0075 - e) * face;
  // Hands: fingers need ~8 vertices around.
  double hand = smoothstep01((ax - 0.62) / 0.09);
  e = e + (0.0056 - e) * hand;
  return s * e;
}

}  // namespace spa::synth::bodygen
