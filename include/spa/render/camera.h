// A pinhole (or orthographic) camera that frames an axis-aligned box from a yaw/pitch orbit.
// World is Y-up (SMPL-X); yaw 0 looks at the front of the body (from +Z towards -Z).
#pragma once
#include <Eigen/Geometry>

namespace spa::render {

struct CameraOptions {
  int width = 512, height = 512;  // pixels
  float yaw_deg = 0;              // orbit about +Y (positive turns the camera towards +X)
  float pitch_deg = 0;            // positive looks down from above
  float fov_deg = 30;             // vertical field of view; 0 = orthographic projection
  float margin = 1.08f;           // >= 1: empty border around the framed box
};

struct Camera {
  Eigen::Vector3f eye, forward, right, up;  // orthonormal; forward points into the scene
  float tan_half_fov_y = 0;                 // > 0: perspective
  float ortho_half_height = 0;              // > 0: orthographic, half the image height in metres
  int width = 0, height = 0;
  bool orthographic() const { return tan_half_fov_y <= 0; }

  // Ray through image position (px, py): pixel (x, y) covers [x, x+1) x [y, y+1), row 0 at the
  // top, so a pixel centre is (x + 0.5, y + 0.5). dir is unit length.
  void ray(float px, float py, Eigen::Vector3f* origin, Eigen::Vector3f* dir) const;
  // Image position (px, py) of a world point and its depth along `forward`.
  Eigen::Vector3f project(const Eigen::Vector3f& p) const;
};

// Camera at yaw/pitch around the box centre, as close as possible with the whole box in view.
Camera frame_camera(const Eigen::AlignedBox3f& box, const CameraOptions& options);

}  // namespace spa::render
