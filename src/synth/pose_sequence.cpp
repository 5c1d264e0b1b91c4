#include "spa/synth/pose_sequence.h"

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "spa/core/rng.h"

namespace spa::synth {

namespace {

constexpr int kJoints = 55;
// SMPL-X joints used below (docs/METHOD.md section 12).
enum J {
  Pelvis = 0, LHip = 1, RHip = 2, Spine1 = 3, LKnee = 4, RKnee = 5, Spine2 = 6, LAnkle = 7, RAnkle = 8,
  Spine3 = 9, Neck = 12, LCollar = 13, RCollar = 14, Head = 15, LShoulder = 16, RShoulder = 17,
  LElbow = 18, RElbow = 19, LWrist = 20, RWrist = 21, Jaw = 22, LEye = 23, REye = 24, LHand0 = 25, RHand0 = 40
};

using Pose = std::array<std::array<double, 3>, kJoints>;

void add(Pose& p, int j, double x, double y, double z) {
  p[j][0] += x;
  p[j][1] += y;
  p[j][2] += z;
}

// The relaxed base pose: arms about 50 degrees below horizontal, slight elbow bend.
Pose base_pose() {
  Pose p{};
  add(p, LShoulder, 0, 0, -0.85);
  add(p, RShoulder, 0, 0, 0.85);
  add(p, LElbow, 0, -0.25, 0);
  add(p, RElbow, 0, 0.25, 0);
  return p;
}

// Archetypes: pose offsets at cycle phase t (in cycles). Signs (docs/METHOD.md section 12, joint axes parallel to
// world at rest, Y up, +Z forward, body's left at +X): hip flexion -x, knee flexion +x, spine
// forward bend +x, left arm raise +z (right -z), left elbow flexion -y (right +y).
void walk(Pose& p, double t, double a) {
  const double s = std::sin(2 * M_PI * t), c = std::cos(2 * M_PI * t);
  add(p, LHip, -0.45 * a * s, 0, 0);
  add(p, RHip, 0.45 * a * s, 0, 0);
  add(p, LKnee, a * (0.15 + 0.45 * std::max(0.0, c)), 0, 0);
  add(p, RKnee, a * (0.15 + 0.45 * std::max(0.0, -c)), 0, 0);
  add(p, LAnkle, 0.15 * a * s, 0, 0);
  add(p, RAnkle, -0.15 * a * s, 0, 0);
  add(p, LShoulder, 0.35 * a * s, 0, 0);  // arms swing against the legs
  add(p, RShoulder, -0.35 * a * s, 0, 0);
  add(p, LElbow, 0, -0.2 * a * (1 + s), 0);
  add(p, RElbow, 0, 0.2 * a * (1 - s), 0);
  add(p, Spine2, 0, 0.08 * a * s, 0);
}

void arm_raise(Pose& p, double t, double a) {
  const double l = 0.5 * (1 - std::cos(2 * M_PI * t)), r = 0.5 * (1 - std::cos(2 * M_PI * t + 0.9));
  add(p, LShoulder, -0.2 * a * l, 0, 1.5 * a * l);
  add(p, RShoulder, -0.2 * a * r, 0, -1.5 * a * r);
  add(p, LElbow, 0, -0.9 * a * l * l, 0);
  add(p, RElbow, 0, 0.9 * a * r * r, 0);
  add(p, Spine3, 0, 0, 0.06 * a * (l - r));
  add(p, Head, -0.12 * a * (l + r) * 0.5, 0, 0);
}

void squat(Pose& p, double t, double a) {
  const double s = 0.5 * (1 - std::cos(2 * M_PI * t));
  add(p, LHip, -1.3 * a * s, 0, 0.12 * a * s);
  add(p, RHip, -1.3 * a * s, 0, -0.12 * a * s);
  add(p, LKnee, 1.9 * a * s, 0, 0);
  add(p, RKnee, 1.9 * a * s, 0, 0);
  add(p, LAnkle, -0.6 * a * s, 0, 0);  // keeps the feet flat: hip + knee + ankle ~ 0
  add(p, RAnkle, -0.6 * a * s, 0, 0);
  add(p, Spine1, 0.3 * a * s, 0, 0);
  add(p, LShoulder, -0.9 * a * s, 0, 0.5 * a * s);  // arms forward for balance
  add(p, RShoulder, -0.9 * a * s, 0, -0.5 * a * s);
}

void reach(Pose& p, double t, double a) {
  const double s = 0.5 * (1 - std::cos(2 * M_PI * t)), w = std::sin(2 * M_PI * t);
  add(p, Spine1, 0.15 * a * s, 0.25 * a * w, 0);
  add(p, Spine2, 0.1 * a * s, 0.2 * a * w, 0);
  add(p, RShoulder, -1.1 * a * s, 0, -0.6 * a * s);
  add(p, RElbow, 0, 0.5 * a * (1 - s), 0);
  add(p, LShoulder, 0, 0, -0.2 * a * s);
  add(p, LElbow, 0, -0.8 * a * s, 0);
  add(p, Neck, 0.1 * a * s, 0.2 * a * w, 0);
}

void jumping_jack(Pose& p, double t, double a) {
  const double s = 0.5 * (1 - std::cos(2 * M_PI * t));
  add(p, LShoulder, 0, 0, 1.6 * a * s);
  add(p, RShoulder, 0, 0, -1.6 * a * s);
  add(p, LHip, 0, 0, 0.35 * a * s);
  add(p, RHip, 0, 0, -0.35 * a * s);
  add(p, LElbow, 0, -0.3 * a * s, 0);
  add(p, RElbow, 0, 0.3 * a * s, 0);
}

using Archetype = void (*)(Pose&, double, double);
const Archetype kArchetypes[] = {walk, arm_raise, squat, reach, jumping_jack};
constexpr int kNumArchetypes = 5;

// Joint limits [lo, hi] per axis; generous except where anatomy is one-sided (knees, elbows).
void clamp_limits(Pose& p) {
  for (int j = 1; j < kJoints; ++j)
    for (int k = 0; k < 3; ++k) p[j][k] = std::clamp(p[j][k], -1.7, 1.7);
  for (int j : {LKnee, RKnee}) {
    p[j][0] = std::clamp(p[j][0], 0.0, 2.3);
    p[j][1] = std::clamp(p[j][1], -0.1, 0.1);
    p[j][2] = std::clamp(p[j][2], -0.1, 0.1);
  }
  p[LElbow][1] = std::clamp(p[LElbow][1], -2.3, 0.0);
  p[RElbow][1] = std::clamp(p[RElbow][1], 0.0, 2.3);
  for (int j : {Spine1, Spine2, Spine3, Neck, Head})
    for (int k = 0; k < 3; ++k) p[j][k] = std::clamp(p[j][k], -0.6, 0.6);
  p[Jaw][0] = std::clamp(p[Jaw][0], 0.0, 0.4);
  p[Jaw][1] = std::clamp(p[Jaw][1], -0.05, 0.05);
  p[Jaw][2] = std::clamp(p[Jaw][2], -0.05, 0.05);
}

// A smooth random signal: sum of two low-frequency sinusoids (frequencies in cycles per take).
struct Wiggle {
  double amp[2], freq[2], phase[2];
  Wiggle(Rng& rng, double amplitude) {
    for (int i = 0; i < 2; ++i) {
      amp[i] = amplitude * rng.uniform(0.3, 1.0) / (i + 1);
      freq[i] = rng.uniform(0.3, 1.5) * (i + 1);
      phase[i] = rng.uniform(0, 2 * M_PI);
    }
  }
  double operator()(double u) const {
    return amp[0] * std::sin(2 * M_PI * freq[0] * u + phase[0]) + amp[1] * std::sin(2 * M_PI * freq[1] * u + phase[1]);
  }
};

}  // namespace

std::vector<PoseFrame> make_pose_sequence(const PoseSequenceOptions& o) {
  SPA_CHECK(o.frames >= 1, "make_pose_sequence: frames = {} must be >= 1", o.frames);
  SPA_CHECK(o.fps > 0, "make_pose_sequence: fps = {} must be positive", o.fps);
  SPA_CHECK(o.num_expression >= 0, "make_pose_sequence: num_expression = {} must be >= 0", o.num_expression);
  // Separate random streams for train and test takes: test poses come from mixtures the
  // training takes never draw.
  Rng rng(o.seed, (o.test ? 1000003ull : 17ull) + 7919ull * static_cast<uint64_t>(o.take));
  const double a = o.amplitude;
  // Train takes: one main archetype (cycling through them) plus a weak second one. Test takes:
  // two archetypes at comparable strength, with a different cycle speed range.
  double mix[kNumArchetypes] = {0, 0, 0, 0, 0};
  const int primary = o.test ? static_cast<int>(rng.below(kNumArchetypes)) : o.take % kNumArchetypes;
  int second = static_cast<int>(rng.below(kNumArchetypes - 1));
  if (second >= primary) ++second;
  mix[primary] = o.test ? rng.uniform(0.6, 0.9) : rng.uniform(0.8, 1.0);
  mix[second] = o.test ? rng.uniform(0.5, 0.8) : rng.uniform(0.0, 0.25);
  const double duration = o.frames / o.fps;
  const double cycles = o.test ? rng.uniform(1.2, 1.8) : rng.uniform(0.7, 1.1);  // per take
  const double phase0 = rng.uniform(0, 1);
  const double heading = rng.uniform(-M_PI, M_PI);
  const double speed = mix[0] * rng.uniform(0.6, 1.2);  // m/s, only walking moves forward

  std::vector<Wiggle> joint_wiggle;  // [55 * 3]
  for (int j = 0; j < kJoints; ++j)
    for (int k = 0; k < 3; ++k) joint_wiggle.emplace_back(rng, j >= LHand0 ? 0.0 : (j == Pelvis ? 0.03 : 0.08));
  // Hands: a grasp-like curl per hand, fingers slightly staggered.
  Wiggle curl[2] = {Wiggle(rng, 0.5), Wiggle(rng, 0.5)};
  double curl_mean[2] = {rng.uniform(0.2, 0.7), rng.uniform(0.2, 0.7)};
  double finger_gain[2][5];
  for (auto& h : finger_gain)
    for (double& g : h) g = rng.uniform(0.7, 1.2);
  Wiggle jaw(rng, 0.12), gaze_x(rng, 0.12), gaze_y(rng, 0.2);
  std::vector<Wiggle> expr;
  for (int e = 0; e < o.num_expression; ++e) expr.emplace_back(rng, 1.2 / (1 + 0.3 * e));

  std::vector<PoseFrame> out(static_cast<size_t>(o.frames));
  for (int f = 0; f < o.frames; ++f) {
    const double u = o.frames > 1 ? static_cast<double>(f) / (o.frames - 1) : 0.0;  // 0..1 over the take
    const double t = phase0 + cycles * u;
    Pose p = base_pose();
    for (int k = 0; k < kNumArchetypes; ++k)
      if (mix[k] > 0) kArchetypes[k](p, t, a * mix[k]);
    for (int j = 0; j < LHand0; ++j)
      for (int k = 0; k < 3; ++k) p[j][k] += a * joint_wiggle[static_cast<size_t>(j * 3 + k)](u);
    // Fingers (hand joint order: index, middle, pinky, ring, thumb; 3 joints each). Flexion is
    // about -z for the left hand and +z for the right (palms down); the thumb flexes about +x.
    for (int h = 0; h < 2; ++h) {
      const double c = std::clamp(curl_mean[h] + a * curl[h](u), 0.0, 1.0);
      const int j0 = h == 0 ? LHand0 : RHand0;
      const double sign = h == 0 ? -1.0 : 1.0;
      for (int finger = 0; finger < 5; ++finger)
        for (int seg = 0; seg < 3; ++seg) {
          const int j = j0 + finger * 3 + seg;
          const double g = finger_gain[h][finger] * c;
          if (finger == 4) {
            add(p, j, (seg == 0 ? 0.3 : 0.5) * g, 0, sign * 0.2 * g);
          } else {
            const double seg_gain = seg == 0 ? 0.9 : (seg == 1 ? 1.2 : 0.8);
            add(p, j, 0, sign * 0.08 * (finger - 1.5) * g, sign * seg_gain * g);
          }
        }
    }
    p[Jaw][0] += std::max(0.0, 0.12 + a * jaw(u));
    for (int eye : {LEye, REye}) add(p, eye, a * gaze_x(u), a * gaze_y(u), 0);
    clamp_limits(p);

    PoseFrame& fr = out[static_cast<size_t>(f)];
    // Global orientation: heading about +y plus the pelvis wiggle.
    fr.global_orient = {static_cast<float>(p[Pelvis][0]), static_cast<float>(heading + p[Pelvis][1]),
                        static_cast<float>(p[Pelvis][2])};
    const double dist = speed * duration * u;
    fr.transl = {static_cast<float>(dist * std::sin(heading)), 0.0f, static_cast<float>(dist * std::cos(heading))};
    for (int j = 1; j <= 21; ++j)
      for (int k = 0; k < 3; ++k) fr.body_pose[static_cast<size_t>((j - 1) * 3 + k)] = static_cast<float>(p[j][k]);
    for (int k = 0; k < 3; ++k) {
      fr.jaw_pose[k] = static_cast<float>(p[Jaw][k]);
      fr.leye_pose[k] = static_cast<float>(p[LEye][k]);
      fr.reye_pose[k] = static_cast<float>(p[REye][k]);
    }
    for (int j = 0; j < 15; ++j)
      for (int k = 0; k < 3; ++k) {
        fr.left_hand_pose[static_cast<size_t>(j * 3 + k)] = static_cast<float>(p[LHand0 + j][k]);
        fr.right_hand_pose[static_cast<size_t>(j * 3 + k)] = static_cast<float>(p[RHand0 + j][k]);
      }
    fr.expression.resize(static_cast<size_t>(o.num_expression));
    for (int e = 0; e < o.num_expression; ++e)
      fr.expression[static_cast<size_t>(e)] = static_cast<float>(std::clamp(a * expr[static_cast<size_t>(e)](u), -2.0, 2.0));
  }
  return out;
}

}  // namespace spa::synth
