#include "spa/render/camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "spa/core/error.h"

namespace spa::render {

void Camera::ray(float px, float py, Eigen::Vector3f* origin, Eigen::Vector3f* dir) const {
  const float sx = (2.0f * px / width - 1.0f), sy = (1.0f - 2.0f * py / height);
  const float aspect = static_cast<float>(width) / height;
  if (orthographic()) {
    *origin = eye + right * (sx * ortho_half_height * aspect) + up * (sy * ortho_half_height);
    *dir = forward;
  } else {
    *origin = eye;
    *dir = (forward + right * (sx * tan_half_fov_y * aspect) + up * (sy * tan_half_fov_y)).normalized();
  }
}

Eigen::Vector3f Camera::project(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f d = p - eye;
  const float x = d.dot(right), y = d.dot(up), z = d.dot(forward);
  const float aspect = static_cast<float>(width) / height;
  float sx, sy;
  if (orthographic()) {
    sx = x / (ortho_half_height * aspect);
    sy = y / ortho_half_height;
  } else {
    sx = x / (z * tan_half_fov_y * aspect);
    sy = y / (z * tan_half_fov_y);
  }
  return {(sx + 1.0f) * 0.5f * width, (1.0f - sy) * 0.5f * height, z};
}

Camera frame_camera(const Eigen::AlignedBox3f& box, const CameraOptions& o) {
  SPA_CHECK(o.width > 0 && o.height > 0, "camera: image size must be positive, got {}x{}", o.width, o.height);
  SPA_CHECK(!box.isEmpty() && box.min().allFinite() && box.max().allFinite(),
            "camera: cannot frame an empty or non-finite bounding box");
  SPA_CHECK(o.fov_deg >= 0 && o.fov_deg < 170, "camera: fov_deg must be in [0, 170), got {}", o.fov_deg);
  SPA_CHECK(o.margin >= 1, "camera: margin must be >= 1, got {}", o.margin);
  const float yaw = o.yaw_deg * float(M_PI) / 180, pitch = o.pitch_deg * float(M_PI) / 180;
  // Direction from the centre to the eye: +Z at yaw 0, raised by pitch.
  const Eigen::Vector3f to_eye(std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch));
  Camera cam;
  cam.width = o.width;
  cam.height = o.height;
  cam.forward = -to_eye;
  const Eigen::Vector3f world_up = std::abs(to_eye.y()) > 0.999f ? Eigen::Vector3f(0, 0, -1) : Eigen::Vector3f(0, 1, 0);
  cam.right = cam.forward.cross(world_up).normalized();
  cam.up = cam.right.cross(cam.forward).normalized();
  const Eigen::Vector3f c = box.center();
  const float aspect = static_cast<float>(o.width) / o.height;
  float hx = 0, hy = 0, hz = 0, dist = 0;
  const float tan_y = std::tan(o.fov_deg * float(M_PI) / 360), tan_x = tan_y * aspect;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f q = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(k)) - c;
    const float x = std::abs(q.dot(cam.right)), y = std::abs(q.dot(cam.up)), z = q.dot(to_eye);
    hx = std::max(hx, x);
    hy = std::max(hy, y);
    hz = std::max(hz, std::abs(z));
    if (tan_y > 0) dist = std::max({dist, z + o.margin * x / tan_x, z + o.margin * y / tan_y});
  }
  if (tan_y > 0) {
    cam.tan_half_fov_y = tan_y;
    cam.eye = c + to_eye * std::max(dist, 1e-6f);
  } else {
    cam.ortho_half_height = std::max(o.margin * std::max(hy, hx / aspect), 1e-6f);
    cam.eye = c + to_eye * (2 * hz + 1e-3f);  // in front of the whole box
  }
  return cam;
}

}  // namespace spa::render
