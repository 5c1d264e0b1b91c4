#include "spa/export/gltf_export.h"

#include <algorithm>
#include <cstring>
#include <numeric>

#include "spa/core/error.h"
#include "gltf_buffers.h"

namespace spa::exporter {

const std::vector<std::string>& smplx_joint_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {"pelvis",         "left_hip",       "right_hip",   "spine1",      "left_knee",
                                  "right_knee",     "spine2",         "left_ankle",  "right_ankle", "spine3",
                                  "left_foot",      "right_foot",     "neck",        "left_collar", "right_collar",
                                  "head",           "left_shoulder",  "right_shoulder", "left_elbow", "right_elbow",
                                  "left_wrist",     "right_wrist",    "jaw",         "left_eye",    "right_eye"};
    for (const char* side : {"left", "right"})
      for (const char* finger : {"index", "middle", "pinky", "ring", "thumb"})
        for (int k = 1; k <= 3; ++k) n.push_back(fmt::format("{}_{}{}", side, finger, k));
    return n;
  }();
  return names;
}

using detail::add_accessor;
using detail::add_float_accessor;
using detail::add_view;

namespace {

// The clip as one animation: a rotation channel per joint node, a translation channel for the root.
void add_clip(tinygltf::Model& m, const SkeletalClip& clip, int64_t J, const std::string& where) {
  const int64_t T = clip.frames();
  SPA_CHECK(T > 0 && clip.fps > 0, "{}: animation '{}' needs frames and a positive frame rate, got {} frames at {} fps",
            where, clip.name, T, clip.fps);
  SPA_CHECK(static_cast<int64_t>(clip.rotations.size()) == T * J,
            "{}: animation '{}' has {} rotations, expected {} frames x {} joints", where, clip.name,
            clip.rotations.size(), T, J);
  std::vector<float> times(T);
  for (int64_t t = 0; t < T; ++t) times[t] = static_cast<float>(t / clip.fps);
  const int input = add_float_accessor(m, times.data(), T, 1, 0, true);
  tinygltf::Animation anim;
  anim.name = clip.name;
  auto add_channel = [&](const std::vector<float>& values, int comps, int node, const char* target_path) {
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = add_float_accessor(m, values.data(), T, comps, 0, false);
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(anim.samplers.size() - 1);
    c.target_node = node;
    c.target_path = target_path;
    anim.channels.push_back(c);
  };
  std::vector<float> q(4 * T);
  for (int64_t j = 0; j < J; ++j) {
    for (int64_t t = 0; t < T; ++t) {
      Eigen::Quaternionf r = clip.rotations[t * J + j].normalized();
      // Consecutive keys in the same hemisphere, so LINEAR (slerp) takes the short way.
      if (t > 0 && r.coeffs().dot(Eigen::Map<const Eigen::Vector4f>(&q[4 * (t - 1)])) < 0) r.coeffs() *= -1;
      Eigen::Vector4f::Map(&q[4 * t]) = r.coeffs();  // Eigen's coeffs are x, y, z, w as glTF's
    }
    add_channel(q, 4, static_cast<int>(j), "rotation");
  }
  std::vector<float> tr(clip.root_translation.data(), clip.root_translation.data() + 3 * T);
  add_channel(tr, 3, 0, "translation");
  m.animations.push_back(anim);
}

}  // namespace

void write_glb(const fs::path& path, const RiggedMesh& rig, const SkeletalClip* clip) {
  const Mesh& mesh = rig.mesh;
  const int64_t V = mesh.num_vertices(), J = rig.rest_joints.rows();
  SPA_CHECK(V > 0 && mesh.num_faces() > 0, "{}: glTF export needs a triangle mesh, got {} vertices and {} faces",
            path.string(), V, mesh.num_faces());
  SPA_CHECK(rig.weights.rows() == V && rig.weights.cols() == J,
            "{}: skinning weights are {}x{}, expected {}x{} (vertices x joints)", path.string(), rig.weights.rows(),
            rig.weights.cols(), V, J);
  SPA_CHECK(static_cast<int64_t>(rig.parents.size()) == J, "{}: {} parents for {} joints", path.string(),
            rig.parents.size(), J);
  validate_mesh(mesh, path.string());
  std::vector<std::string> names = rig.joint_names;
  if (names.empty()) {
    if (J == 55) names = smplx_joint_names();
    else
      for (int64_t j = 0; j < J; ++j) names.push_back(fmt::format("joint_{}", j));
  }

  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "spa " SPA_VERSION;
  m.buffers.resize(1);

  // Geometry.
  std::vector<float> pos(mesh.vertices.data(), mesh.vertices.data() + 3 * V);
  const int pos_acc = add_accessor(m, add_view(m, pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, V);
  const Eigen::RowVector3f lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
  m.accessors[pos_acc].minValues = {lo.x(), lo.y(), lo.z()};
  m.accessors[pos_acc].maxValues = {hi.x(), hi.y(), hi.z()};
  const MatX3f normals = mesh.has_normals() ? mesh.normals : per_vertex_normals(mesh.vertices, mesh.faces);
  const int nrm_acc = add_accessor(m, add_view(m, normals.data(), 12 * V, TINYGLTF_TARGET_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, V);
  std::vector<uint32_t> idx(mesh.faces.data(), mesh.faces.data() + 3 * mesh.num_faces());
  const int idx_acc = add_accessor(m, add_view(m, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());

  // Skinning: the 4 largest weights per vertex, renormalised (glTF's JOINTS_0 / WEIGHTS_0).
  std::vector<uint16_t> joints(4 * V, 0);
  std::vector<float> weights(4 * V, 0.f);
  std::vector<int> order(J);
  for (int64_t v = 0; v < V; ++v) {
    std::iota(order.begin(), order.end(), 0);
    const int keep = static_cast<int>(std::min<int64_t>(4, J));
    std::partial_sort(order.begin(), order.begin() + keep, order.end(),
                      [&](int a, int b) { return rig.weights(v, a) > rig.weights(v, b); });
    float sum = 0;
    for (int k = 0; k < keep; ++k) sum += std::max(0.f, rig.weights(v, order[k]));
    SPA_CHECK(sum > 0, "{}: vertex {} has no positive skinning weight", path.string(), v);
    for (int k = 0; k < keep; ++k) {
      weights[4 * v + k] = std::max(0.f, rig.weights(v, order[k])) / sum;
      // glTF: a slot with zero weight names joint 0 (the validator warns otherwise).
      joints[4 * v + k] = weights[4 * v + k] > 0 ? static_cast<uint16_t>(order[k]) : 0;
    }
  }
  const int jnt_acc = add_accessor(m, add_view(m, joints.data(), joints.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, V);
  const int wgt_acc = add_accessor(m, add_view(m, weights.data(), weights.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, V);

  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.indices = idx_acc;
  prim.attributes = {{"POSITION", pos_acc}, {"NORMAL", nrm_acc}, {"JOINTS_0", jnt_acc}, {"WEIGHTS_0", wgt_acc}};
  if (mesh.has_colors()) {
    std::vector<uint8_t> rgba(4 * V);
    for (int64_t v = 0; v < V; ++v) {
      for (int c = 0; c < 3; ++c) rgba[4 * v + c] = mesh.colors(v, c);
      rgba[4 * v + 3] = 255;
    }
    prim.attributes["COLOR_0"] = add_accessor(m, add_view(m, rgba.data(), rgba.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, V, true);
  }
  if (rig.part_labels.size() > 0) {
    SPA_CHECK(rig.part_labels.size() == V, "{}: {} part labels for {} vertices", path.string(), rig.part_labels.size(), V);
    const std::vector<float> part(rig.part_labels.data(), rig.part_labels.data() + V);
    prim.attributes["_PART"] = add_float_accessor(m, part.data(), V, 1, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  }
  tinygltf::Mesh gm;
  gm.name = "avatar";
  gm.primitives.push_back(prim);
  m.meshes.push_back(gm);

  // Skeleton: joint nodes 0..J-1 (local axes parallel to world at rest, as in SMPL-X), then the mesh node.
  std::vector<float> ibm(16 * J, 0.f);
  for (int64_t j = 0; j < J; ++j) {
    tinygltf::Node n;
    n.name = names[j];
    const int p = rig.parents[j];
    SPA_CHECK(p < j, "{}: joint {} has parent {}; parents must precede children", path.string(), j, p);
    const Eigen::RowVector3f t = p < 0 ? Eigen::RowVector3f(rig.rest_joints.row(j))
                                       : Eigen::RowVector3f(rig.rest_joints.row(j) - rig.rest_joints.row(p));
    n.translation = {t.x(), t.y(), t.z()};
    m.nodes.push_back(n);
    if (p >= 0) m.nodes[p].children.push_back(static_cast<int>(j));
    float* M = &ibm[16 * j];  // column-major inverse bind matrix: translation by -joint
    M[0] = M[5] = M[10] = M[15] = 1.f;
    for (int c = 0; c < 3; ++c) M[12 + c] = -rig.rest_joints(j, c);
  }
  tinygltf::Skin skin;
  skin.name = "smplx";
  for (int64_t j = 0; j < J; ++j) skin.joints.push_back(static_cast<int>(j));
  skin.skeleton = 0;
  skin.inverseBindMatrices = add_accessor(m, add_view(m, ibm.data(), ibm.size() * 4, 0),
                                          TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, J);
  m.skins.push_back(skin);
  tinygltf::Node mesh_node;
  mesh_node.name = "avatar_mesh";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  m.nodes.push_back(mesh_node);

  tinygltf::Scene scene;
  scene.nodes = {0, static_cast<int>(J)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  if (clip) add_clip(m, *clip, J, path.string());

  write_file_atomic(path, [&](const fs::path& tmp) {
    tinygltf::TinyGLTF writer;
    SPA_CHECK(writer.WriteGltfSceneToFile(&m, tmp.string(), true, true, false, true), "cannot write glTF '{}'",
              path.string());
  });
}

namespace {
template <class T>
std::vector<T> read_accessor(const tinygltf::Model& m, int index, int comps, const std::string& what) {
  SPA_CHECK(index >= 0 && index < static_cast<int>(m.accessors.size()), "glTF: missing accessor for {}", what);
  const auto& a = m.accessors[index];
  const auto& view = m.bufferViews[a.bufferView];
  const auto& buf = m.buffers[view.buffer].data;
  const size_t stride = view.byteStride ? view.byteStride : sizeof(T) * comps;
  std::vector<T> out(a.count * comps);
  for (size_t i = 0; i < a.count; ++i) {
    const size_t off = view.byteOffset + a.byteOffset + i * stride;
    SPA_CHECK(off + sizeof(T) * comps <= buf.size(), "glTF: accessor for {} runs past its buffer", what);
    std::memcpy(&out[i * comps], buf.data() + off, sizeof(T) * comps);
  }
  return out;
}
}  // namespace

RiggedMesh read_glb(const fs::path& path) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  SPA_CHECK(loader.LoadBinaryFromFile(&m, &err, &warn, path.string()), "cannot read glTF '{}': {}", path.string(),
            err);
  SPA_CHECK(m.meshes.size() == 1 && m.meshes[0].primitives.size() == 1 && m.skins.size() == 1,
            "'{}': expected one mesh with one primitive and one skin", path.string());
  const auto& prim = m.meshes[0].primitives[0];
  auto attr = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  RiggedMesh rig;
  const auto pos = read_accessor<float>(m, attr("POSITION"), 3, "POSITION");
  const int64_t V = static_cast<int64_t>(pos.size() / 3);
  rig.mesh.vertices = Eigen::Map<const MatX3f>(pos.data(), V, 3);
  const auto idx = read_accessor<uint32_t>(m, prim.indices, 1, "indices");
  rig.mesh.faces.resize(static_cast<int64_t>(idx.size() / 3), 3);
  for (size_t i = 0; i < idx.size(); ++i) rig.mesh.faces.data()[i] = static_cast<int32_t>(idx[i]);
  if (attr("COLOR_0") >= 0) {
    const auto rgba = read_accessor<uint8_t>(m, attr("COLOR_0"), 4, "COLOR_0");
    rig.mesh.colors.resize(V, 3);
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) rig.mesh.colors(v, c) = rgba[4 * v + c];
  }
  const auto& skin = m.skins[0];
  const int64_t J = static_cast<int64_t>(skin.joints.size());
  std::vector<int> node_to_joint(m.nodes.size(), -1);
  for (int64_t j = 0; j < J; ++j) node_to_joint[skin.joints[j]] = static_cast<int>(j);
  rig.parents.assign(J, -1);
  for (size_t n = 0; n < m.nodes.size(); ++n)
    for (int c : m.nodes[n].children)
      if (node_to_joint[c] >= 0) rig.parents[node_to_joint[c]] = node_to_joint[n];
  rig.rest_joints.resize(J, 3);
  for (int64_t j = 0; j < J; ++j) {
    const auto& t = m.nodes[skin.joints[j]].translation;
    Eigen::RowVector3f local = t.size() == 3 ? Eigen::RowVector3f(t[0], t[1], t[2]) : Eigen::RowVector3f::Zero();
    rig.rest_joints.row(j) = rig.parents[j] >= 0 ? Eigen::RowVector3f(rig.rest_joints.row(rig.parents[j]) + local) : local;
    rig.joint_names.push_back(m.nodes[skin.joints[j]].name);
  }
  const auto jnt = read_accessor<uint16_t>(m, attr("JOINTS_0"), 4, "JOINTS_0");
  const auto wgt = read_accessor<float>(m, attr("WEIGHTS_0"), 4, "WEIGHTS_0");
  rig.weights = MatXf::Zero(V, J);
  for (int64_t v = 0; v < V; ++v)
    for (int k = 0; k < 4; ++k) {
      SPA_CHECK(jnt[4 * v + k] < J, "'{}': vertex {} uses joint {} of {}", path.string(), v, jnt[4 * v + k], J);
      rig.weights(v, jnt[4 * v + k]) += wgt[4 * v + k];
    }
  return rig;
}

}  // namespace spa::exporter
