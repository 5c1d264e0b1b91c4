// Internals of the synthetic body model (spa/synth/synthetic_model.h), shared by its .cpp files:
// the skeleton and implicit body design, the half-surface mesher, skinning and blendshapes.
#pragma once
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <vector>

#include "spa/body/parts.h"
#include "spa/synth/synthetic_model.h"

namespace spa::synth::bodygen {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
constexpr int kJoints = 55;

// SMPL-X joint parents (docs/METHOD.md section 12).
const std::vector<int>& smplx_parents();
// The joint at the mirror position (left <-> right; midline joints map to themselves).
using body::mirror_joint;

enum class PrimKind { RoundCone, Ellipsoid, RoundBox };

// Groups of primitives, combined by fixed smooth or hard unions (see body_field).
enum Group { kTorso = 0, kHead, kArm, kPalm, kFingers, kLeg, kNumGroups };

// One implicit primitive. Left-side primitives (side = +1) are mirrored to the right (side = -1).
struct Primitive {
  PrimKind kind = PrimKind::RoundCone;
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();  // round cone: axis end points; others: a = centre
  double ra = 0, rb = 0;                    // round cone radii at a and b; round box: rounding
  Vec3 radii = Vec3::Ones();                // ellipsoid radii / round box half extents (local)
  Mat3 R = Mat3::Identity();                // local frame (columns) of ellipsoid / round box
  double flat = 1.0;                        // round cone: cross-section scale along world y
  double k = 0.0;                           // smooth-union radius with the group so far
  int group = kTorso;
  int side = 0;                             // +1 left, -1 right, 0 midline
  // Skinning: the primitive moves with `joint`; along the bone joint -> `tail` (bone_b) it blends
  // into `tail` over band_b, and towards the parent over band_a (measured along this bone's axis,
  // or along the parent's bone when parent_axis is set, e.g. so the heel follows the ankle).
  int joint = 0, tail = -1;
  Vec3 bone_a = Vec3::Zero(), bone_b = Vec3::Zero();
  double band_a = 0, band_b = 0;
  bool parent_axis = false;
  double tau = 0.01;                        // membership width (m) for skinning
  bool subtract = false;                    // smooth subtraction (eye sockets)
  Vec3 bound_c = Vec3::Zero();              // bounding sphere (culling in body_field)
  double bound_r = 0;
  void update_bound();
  double eval(const Vec3& p) const;         // signed distance estimate (< 0 inside)
  Primitive mirrored() const;               // x -> -x, joints to their mirror
};

struct Eyeball {
  Vec3 centre;
  double radius;
  int joint;
};

struct BodyDesign {
  std::array<Vec3, kJoints> joints;         // rest joint locations
  std::vector<Primitive> prims;             // both sides
  std::vector<Eyeball> eyes;                // left, right
  double sole_y = 0;                        // lowest point of the feet
  Vec3 head_centre = Vec3::Zero();
};

// The designed body (standing on y = sole_y).
BodyDesign make_design();
// Smooth union of the primitives (< 0 inside) and its central-difference gradient.
double body_field(const BodyDesign& d, const Vec3& p);
Vec3 body_gradient(const BodyDesign& d, const Vec3& p, double h = 1e-4);
// Per-primitive values at p (same order as d.prims).
void primitive_values(const BodyDesign& d, const Vec3& p, std::vector<double>& out);

// Target edge length (m) at p for a density scale s (1 ~ 10k vertices).
double target_edge(const BodyDesign& d, const Vec3& p, double s);

struct HalfMesh {
  std::vector<Vec3> V;
  std::vector<std::array<int, 3>> F;
  std::vector<char> on_plane;  // vertex lies on x = 0 (the mirror plane)
};
// Marching tetrahedra of body_field on the half-space x >= 0 with grid step h.
HalfMesh march_half(const BodyDesign& d, double h);
// Edge-collapse / flip / tangential-relaxation remesher towards target_edge(., s), projecting
// onto the implicit surface; vertices on x = 0 stay there.
void remesh_half(const BodyDesign& d, HalfMesh& m, double s);

struct FullMesh {
  std::vector<Vec3> V;
  std::vector<std::array<int, 3>> F;
  std::vector<int> mirror;
  std::vector<int> eyeball;  // -1 or the eye joint of the vertex
};
// Mirrors the half mesh across x = 0 and appends the two eyeballs.
FullMesh mirror_and_close(const BodyDesign& d, const HalfMesh& half, int eye_level);

// Skinning weights [V,55] (rows sum to 1, mirror-symmetric).
Eigen::MatrixXd skinning_weights(const BodyDesign& d, const FullMesh& m);
// Regressor [55,V] with J_regressor @ V = joints where a non-negative solution exists; returns
// the regressed joints in `joints_out`.
Eigen::MatrixXd joint_regressor(const BodyDesign& d, const FullMesh& m, const Eigen::MatrixXd& weights,
                                std::array<Vec3, kJoints>& joints_out);

// Vertex normals of the closed mesh (area weighted).
std::vector<Vec3> vertex_normals(const FullMesh& m);
// Shape + expression directions [3V, nb + ne].
Eigen::MatrixXd shape_directions(const BodyDesign& d, const FullMesh& m, const std::array<Vec3, kJoints>& joints,
                                 const Eigen::MatrixXd& weights, int nb, int ne, uint64_t seed,
                                 std::vector<int>& face_vertices);
// Pose correctives [3V, 486].
Eigen::MatrixXd pose_directions(const BodyDesign& d, const FullMesh& m, const std::array<Vec3, kJoints>& joints,
                                const Eigen::MatrixXd& weights, uint64_t seed);
// Hand PCA (rows orthonormal) and mean, left and right (mirrored).
void hand_pca(const std::array<Vec3, kJoints>& joints, uint64_t seed, Eigen::MatrixXd& comp_l, Eigen::MatrixXd& comp_r,
              Eigen::VectorXd& mean_l, Eigen::VectorXd& mean_r);
// Face landmarks (51) and dynamic contour landmarks (79 x 17) as faces + barycentric coords.
void face_landmarks(const BodyDesign& d, const FullMesh& m, std::vector<int64_t>& faces,
                    std::vector<Vec3>& bary, std::vector<int64_t>& dyn_faces, std::vector<Vec3>& dyn_bary);

// Small deterministic generator (splitmix64), independent of the standard library's engines.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  uint64_t next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }
  double normal();
};

inline double smoothstep01(double t) {
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return t * t * (3 - 2 * t);
}
// Smooth step from 0 (u <= -1) to 1 (u >= 1), 0.5 at u = 0.
inline double sstep(double u) { return smoothstep01(0.5 * (u + 1)); }

}  // namespace spa::synth::bodygen
