// How far a pose is from a set of poses: the mean, over the body joints, of the geodesic angle
// between their rotations (angle of R_a^T R_b). Global orientation, hands, jaw and eyes are left
// out: the avatar's pose-dependent networks see the body joints' rotations, and a test pose far
// from every training pose is one the avatar extrapolates to (spa eval reports it per frame).
#pragma once
#include <torch/types.h>

namespace spa::body {

// a [A,3J], b [B,3J] axis-angle body poses (J joints, J >= 1) -> [A,B] mean angle in radians, in
// [0, pi]. Throws naming the shapes when they are not [.,3J] with the same J.
torch::Tensor body_pose_distance(const torch::Tensor& a, const torch::Tensor& b);

// For each pose of a [A,3J], the distance to its nearest pose in b [B,3J] (B >= 1) -> [A].
torch::Tensor nearest_pose_distance(const torch::Tensor& a, const torch::Tensor& b);

}  // namespace spa::body
