// RAII wrapper around an Embree 3 scene holding one triangle mesh or one set of sphere points.
// Shared by the renderer (ray casting), closest_point.h and inside_outside.h (the surface metrics).
#pragma once
#include <embree3/rtcore.h>

#include "spa/core/types.h"

namespace spa::geometry {

// The process-wide Embree device (created on first use; Embree's own thread pool builds the BVH).
RTCDevice embree_device();

// Casts one ray from org along dir over [tnear, inf) through a committed scene; true on a hit,
// whose distance (ray.tfar), primitive and barycentrics rh then holds.
bool intersect1(RTCScene scene, const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear, RTCRayHit* rh);

class EmbreeScene {
 public:
  // vertices: [V,3], faces: [F,3] (indices checked against V). Geometry id 0.
  static EmbreeScene triangles(const MatX3f& vertices, const MatX3i& faces);
  // points: [N,3] sphere centres, radius > 0 (same for all). Geometry id 0, primID = point index.
  static EmbreeScene spheres(const MatX3f& points, float radius);

  EmbreeScene(EmbreeScene&& other) noexcept;
  EmbreeScene& operator=(EmbreeScene&& other) noexcept;
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
  ~EmbreeScene();

  // Committed scene: safe to query from several threads at once.
  RTCScene scene() const { return scene_; }

 private:
  explicit EmbreeScene(RTCScene scene) : scene_(scene) {}
  RTCScene scene_ = nullptr;
};

}  // namespace spa::geometry
