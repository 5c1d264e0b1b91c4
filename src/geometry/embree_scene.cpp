#include "spa/geometry/embree_scene.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "spa/core/error.h"

namespace spa::geometry {

RTCDevice embree_device() {
  static RTCDevice device = [] {
    RTCDevice d = rtcNewDevice(nullptr);
    SPA_CHECK(d != nullptr, "Embree: rtcNewDevice failed (error {})", static_cast<int>(rtcGetDeviceError(nullptr)));
    return d;
  }();
  return device;
}

bool intersect1(RTCScene scene, const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear, RTCRayHit* rh) {
  rh->ray.org_x = org.x(), rh->ray.org_y = org.y(), rh->ray.org_z = org.z();
  rh->ray.dir_x = dir.x(), rh->ray.dir_y = dir.y(), rh->ray.dir_z = dir.z();
  rh->ray.tnear = tnear, rh->ray.tfar = std::numeric_limits<float>::infinity();
  rh->ray.mask = 0xFFFFFFFFu, rh->ray.flags = 0, rh->ray.time = 0, rh->ray.id = 0;
  rh->hit.geomID = RTC_INVALID_GEOMETRY_ID, rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcIntersect1(scene, &ctx, rh);
  return rh->hit.geomID != RTC_INVALID_GEOMETRY_ID;
}

static void check_device(const char* what) {
  const RTCError e = rtcGetDeviceError(embree_device());
  SPA_CHECK(e == RTC_ERROR_NONE, "Embree: {} failed (RTCError {})", what, static_cast<int>(e));
}

// Commits geom, attaches it to scene as geometry id 0 and builds the BVH (`what` names the build in errors).
static RTCScene commit_single(RTCScene scene, RTCGeometry geom, const char* what) {
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(scene, geom, 0);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  check_device(what);
  return scene;
}

EmbreeScene EmbreeScene::triangles(const MatX3f& V, const MatX3i& F) {
  SPA_CHECK(V.rows() > 0 && F.rows() > 0, "Embree: a triangle scene needs vertices and faces (got V = {}, F = {})",
            V.rows(), F.rows());
  for (int64_t f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      SPA_CHECK(F(f, k) >= 0 && F(f, k) < V.rows(), "Embree: face {} references vertex {}, but there are {} vertices", f,
                F(f, k), V.rows());
  RTCDevice device = embree_device();
  RTCScene scene = rtcNewScene(device);
  // Robust mode: watertight triangle tests, so rays along grid lines do not slip between triangles
  // (the ray-parity inside test relies on it).
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // rtcSetNewGeometryBuffer allocates with the padding Embree needs for its SIMD loads.
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), V.rows()));
  auto* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), F.rows()));
  check_device("allocating triangle buffers");
  std::memcpy(vb, V.data(), sizeof(float) * 3 * V.rows());
  for (int64_t i = 0; i < 3 * F.rows(); ++i) ib[i] = static_cast<unsigned>(F.data()[i]);
  return EmbreeScene(commit_single(scene, geom, "building the triangle BVH"));
}

EmbreeScene EmbreeScene::spheres(const MatX3f& P, float radius) {
  SPA_CHECK(P.rows() > 0, "Embree: a point scene needs at least one point");
  SPA_CHECK(radius > 0 && std::isfinite(radius), "Embree: point radius must be positive and finite, got {}", radius);
  RTCDevice device = embree_device();
  RTCScene scene = rtcNewScene(device);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), P.rows()));
  check_device("allocating point buffers");
  Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor>>(vb, P.rows(), 4)
      << P, Eigen::VectorXf::Constant(P.rows(), radius);
  return EmbreeScene(commit_single(scene, geom, "building the point BVH"));
}

EmbreeScene::EmbreeScene(EmbreeScene&& o) noexcept : scene_(o.scene_) { o.scene_ = nullptr; }
EmbreeScene& EmbreeScene::operator=(EmbreeScene&& o) noexcept {
  if (this != &o) {
    if (scene_) rtcReleaseScene(scene_);
    scene_ = o.scene_;
    o.scene_ = nullptr;
  }
  return *this;
}
EmbreeScene::~EmbreeScene() {
  if (scene_) rtcReleaseScene(scene_);
}

}  // namespace spa::geometry
