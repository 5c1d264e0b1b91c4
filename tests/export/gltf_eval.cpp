#include "gltf_eval.h"

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <stdexcept>

namespace spa::test {
namespace {

// Element i of an accessor as doubles (normalised integers mapped to -1..1 / 0..1 as glTF says).
std::vector<double> element(const tinygltf::Model& m, int accessor, size_t i) {
  const auto& a = m.accessors.at(accessor);
  const int comps = tinygltf::GetNumComponentsInType(a.type);
  const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
  const auto& view = m.bufferViews.at(a.bufferView);
  const size_t stride = view.byteStride ? view.byteStride : static_cast<size_t>(comps * size);
  const uint8_t* p = m.buffers.at(view.buffer).data.data() + view.byteOffset + a.byteOffset + i * stride;
  std::vector<double> out(comps);
  for (int c = 0; c < comps; ++c) {
    const uint8_t* q = p + c * size;
    double v = 0;
    switch (a.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, q, 4); v = f; break; }
      case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t s; std::memcpy(&s, q, 2); v = a.normalized ? std::max(s / 32767.0, -1.0) : s; break; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t s; std::memcpy(&s, q, 2); v = a.normalized ? s / 65535.0 : s; break; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = a.normalized ? *q / 255.0 : *q; break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t u; std::memcpy(&u, q, 4); v = u; break; }
      default: throw std::runtime_error("gltf_eval: unsupported component type");
    }
    out[c] = v;
  }
  return out;
}

Eigen::Matrix4d local_matrix(const tinygltf::Node& n, const Eigen::Vector3d& t, const Eigen::Quaterniond& r,
                             const Eigen::Vector3d& s) {
  if (n.matrix.size() == 16) return Eigen::Map<const Eigen::Matrix4d>(n.matrix.data());  // column-major
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = r.toRotationMatrix() * s.asDiagonal();
  M.topRightCorner<3, 1>() = t;
  return M;
}

// World matrices of every node with the animation's channels at key k.
std::vector<Eigen::Matrix4d> world_matrices(const tinygltf::Model& m, int k) {
  const size_t N = m.nodes.size();
  std::vector<Eigen::Vector3d> T(N, Eigen::Vector3d::Zero()), S(N, Eigen::Vector3d::Ones());
  std::vector<Eigen::Quaterniond> R(N, Eigen::Quaterniond::Identity());
  for (size_t i = 0; i < N; ++i) {
    const auto& n = m.nodes[i];
    if (n.translation.size() == 3) T[i] = {n.translation[0], n.translation[1], n.translation[2]};
    if (n.scale.size() == 3) S[i] = {n.scale[0], n.scale[1], n.scale[2]};
    if (n.rotation.size() == 4) R[i] = Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
  }
  if (!m.animations.empty())
    for (const auto& c : m.animations[0].channels) {
      const auto v = element(m, m.animations[0].samplers.at(c.sampler).output, k);
      if (c.target_path == "translation") T[c.target_node] = {v[0], v[1], v[2]};
      if (c.target_path == "scale") S[c.target_node] = {v[0], v[1], v[2]};
      if (c.target_path == "rotation") R[c.target_node] = Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized();
    }
  std::vector<Eigen::Matrix4d> W(N);
  std::vector<int> parent(N, -1);
  for (size_t i = 0; i < N; ++i)
    for (int c : m.nodes[i].children) parent[c] = static_cast<int>(i);
  std::vector<bool> done(N, false);
  std::function<void(size_t)> visit = [&](size_t i) {
    if (done[i]) return;
    const Eigen::Matrix4d L = local_matrix(m.nodes[i], T[i], R[i], S[i]);
    if (parent[i] >= 0) visit(parent[i]);
    W[i] = parent[i] >= 0 ? Eigen::Matrix4d(W[parent[i]] * L) : L;
    done[i] = true;
  };
  for (size_t i = 0; i < N; ++i) visit(i);
  return W;
}

int attribute(const tinygltf::Primitive& p, const char* name) {
  auto it = p.attributes.find(name);
  if (it == p.attributes.end()) throw std::runtime_error(std::string("gltf_eval: no attribute ") + name);
  return it->second;
}

}  // namespace

tinygltf::Model load_glb(const std::string& path) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (!loader.LoadBinaryFromFile(&m, &err, &warn, path)) throw std::runtime_error("cannot load " + path + ": " + err);
  return m;
}

std::vector<float> key_times(const tinygltf::Model& m) {
  const int acc = m.animations.at(0).samplers.at(0).input;
  std::vector<float> t;
  for (size_t i = 0; i < m.accessors.at(acc).count; ++i) t.push_back(static_cast<float>(element(m, acc, i)[0]));
  return t;
}

MatX3f skinned_frame(const tinygltf::Model& m, int k) {
  const auto& prim = m.meshes.at(0).primitives.at(0);
  const auto& skin = m.skins.at(0);
  const auto W = world_matrices(m, k);
  std::vector<Eigen::Matrix4d> joint(skin.joints.size());
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    const auto ibm = element(m, skin.inverseBindMatrices, j);
    joint[j] = W[skin.joints[j]] * Eigen::Map<const Eigen::Matrix4d>(ibm.data());
  }
  const int pos = attribute(prim, "POSITION"), jnt = attribute(prim, "JOINTS_0"), wgt = attribute(prim, "WEIGHTS_0");
  const size_t V = m.accessors.at(pos).count;
  MatX3f out(V, 3);
  for (size_t v = 0; v < V; ++v) {
    const auto p = element(m, pos, v), js = element(m, jnt, v), ws = element(m, wgt, v);
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    for (int i = 0; i < 4; ++i) M += ws[i] * joint.at(static_cast<size_t>(js[i]));
    out.row(v) = (M * Eigen::Vector4d(p[0], p[1], p[2], 1)).head<3>().cast<float>().transpose();
  }
  return out;
}

MatX3f morphed_frame(const tinygltf::Model& m, int k) {
  int node = -1;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (m.nodes[i].mesh == 0) node = static_cast<int>(i);
  const auto& mesh = m.meshes.at(0);
  const auto& prim = mesh.primitives.at(0);
  const size_t K = prim.targets.size();
  std::vector<double> weights(mesh.weights.begin(), mesh.weights.end());
  weights.resize(K, 0.0);
  for (const auto& c : m.animations.at(0).channels)
    if (c.target_path == "weights" && c.target_node == node) {
      const int out = m.animations[0].samplers.at(c.sampler).output;
      for (size_t t = 0; t < K; ++t) weights[t] = element(m, out, k * K + t)[0];
    }
  const auto W = world_matrices(m, k);
  const int pos = attribute(prim, "POSITION");
  const size_t V = m.accessors.at(pos).count;
  MatX3f out(V, 3);
  for (size_t v = 0; v < V; ++v) {
    const auto p = element(m, pos, v);
    Eigen::Vector4d x(p[0], p[1], p[2], 1);
    for (size_t t = 0; t < K; ++t) {
      if (weights[t] == 0) continue;
      const auto d = element(m, prim.targets[t].at("POSITION"), v);
      x.head<3>() += weights[t] * Eigen::Vector3d(d[0], d[1], d[2]);
    }
    out.row(v) = (W[node] * x).head<3>().cast<float>().transpose();
  }
  return out;
}

}  // namespace spa::test
