// Rigged glTF 2.0 export: the avatar's canonical mesh with per-vertex skinning weights and the
// SMPL-X skeleton, so it can be driven in a game engine or three.js, optionally with a motion as a
// skeletal animation clip. What it loses: DeltaNet's pose-dependent offsets (glTF skinning is
// plain LBS; gltf_baked.h keeps them) and appearance beyond vertex colours.
#pragma once
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "spa/core/fs.h"
#include "spa/core/mesh.h"

namespace spa::exporter {

struct RiggedMesh {
  Mesh mesh;                             // canonical-pose mesh: vertices, faces, normals, colours
  MatXf weights;                         // [V,J] skinning weights, rows sum to 1
  MatX3f rest_joints;                    // [J,3] joint positions in the same (canonical) space
  std::vector<int> parents;              // [J], parents[0] = -1
  std::vector<std::string> joint_names;  // [J] (empty: SMPL-X names when J = 55, else joint_i)
  VecXi part_labels;                     // [V] part ids (body/parts.h), written as `_PART`; empty: none
};

// One motion for the skeleton: per frame, every joint node's local rotation and the root node's
// local translation (the other joints keep their rest offsets: SMPL-X bones are rigid).
struct SkeletalClip {
  std::string name = "motion";
  double fps = 30;
  std::vector<Eigen::Quaternionf> rotations;  // [T*J] frame-major: joint j of frame t at t*J + j
  MatX3f root_translation;                    // [T,3]
  int64_t frames() const { return root_translation.rows(); }
};

// Writes a binary glTF (.glb) atomically; keeps the 4 largest weights per vertex (renormalised),
// as glTF's JOINTS_0 / WEIGHTS_0 require. Throws spa::Error on inconsistent shapes.
// With a clip, adds one animation (rotation channels for every joint, translation for the root,
// LINEAR at clip.fps) so the file plays by itself in any glTF viewer.
void write_glb(const fs::path& path, const RiggedMesh& rig, const SkeletalClip* clip = nullptr);

// Reads a .glb written by write_glb (or any single-skin, single-primitive glTF) back: positions,
// faces, colours, dense weights [V,J] and rest joints from the node hierarchy.
RiggedMesh read_glb(const fs::path& path);

// The 55 SMPL-X joint names in model order (docs/METHOD.md section 12).
const std::vector<std::string>& smplx_joint_names();

}  // namespace spa::exporter
