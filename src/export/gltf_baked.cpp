#include "spa/export/gltf_baked.h"

#include <algorithm>
#include <cmath>

#include "gltf_buffers.h"
#include "spa/core/error.h"

namespace spa::exporter {
namespace {

using detail::add_accessor;
using detail::add_float_accessor;
using detail::add_view;

// Positions as int16 units of `step` around `centre`: every key's delta from the base must fit too.
struct Quantiser {
  Eigen::RowVector3d centre = Eigen::RowVector3d::Zero();
  double step = 0;
  bool ok = false;
};

Quantiser choose_quantiser(const BakedMesh& b) {
  Eigen::RowVector3d lo = b.mesh.vertices.colwise().minCoeff().cast<double>(), hi = b.mesh.vertices.colwise().maxCoeff().cast<double>();
  double move = 0;  // largest coordinate change from the base
  for (const auto& k : b.keys) {
    lo = lo.cwiseMin(k.colwise().minCoeff().cast<double>());
    hi = hi.cwiseMax(k.colwise().maxCoeff().cast<double>());
    move = std::max<double>(move, (k - b.mesh.vertices).cwiseAbs().maxCoeff());
  }
  Quantiser q;
  q.centre = 0.5 * (lo + hi);
  // 32000 < 32767 leaves room for rounding in both the positions and the deltas.
  q.step = std::max({0.5 * (hi - lo).maxCoeff(), move, 1e-9}) / 32000.0;
  // A key's position is rebuilt as its own rounded units (base units + integer delta): one rounding.
  q.ok = 0.5 * std::sqrt(3.0) * q.step <= kBakedTolerance;
  return q;
}

std::vector<int16_t> quantise(const MatX3f& p, const Quantiser& q) {
  std::vector<int16_t> out(4 * p.rows(), 0);  // 4 per vertex: glTF aligns vertex elements to 4 bytes
  for (int64_t v = 0; v < p.rows(); ++v)
    for (int c = 0; c < 3; ++c) out[4 * v + c] = static_cast<int16_t>(std::lround((p(v, c) - q.centre[c]) / q.step));
  return out;
}

// An int16 VEC3 accessor (stride 8) with integer min / max.
int add_short3(tinygltf::Model& m, const std::vector<int16_t>& data, int64_t V) {
  const int acc = add_accessor(m, add_view(m, data.data(), data.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER, 8),
                               TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_TYPE_VEC3, V);
  std::vector<double> lo(3, 32767), hi(3, -32768);
  for (int64_t v = 0; v < V; ++v)
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min<double>(lo[c], data[4 * v + c]);
      hi[c] = std::max<double>(hi[c], data[4 * v + c]);
    }
  m.accessors[acc].minValues = lo;
  m.accessors[acc].maxValues = hi;
  return acc;
}

}  // namespace

BakedReport write_baked_glb(const fs::path& path, const BakedMesh& b) {
  const Mesh& mesh = b.mesh;
  const int64_t V = mesh.num_vertices(), K = static_cast<int64_t>(b.keys.size());
  SPA_CHECK(V > 0 && mesh.num_faces() > 0, "{}: baked glTF needs a triangle mesh, got {} vertices and {} faces",
            path.string(), V, mesh.num_faces());
  SPA_CHECK(K > 0 && static_cast<int64_t>(b.times.size()) == K, "{}: {} key frames but {} key times", path.string(),
            K, b.times.size());
  for (int64_t k = 0; k < K; ++k) {
    SPA_CHECK(b.keys[k].rows() == V, "{}: key frame {} has {} vertices, expected {}", path.string(), k,
              b.keys[k].rows(), V);
    SPA_CHECK(k == 0 || b.times[k] > b.times[k - 1], "{}: key time {} ({}) does not increase", path.string(), k,
              b.times[k]);
  }
  validate_mesh(mesh, path.string());

  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "spa " SPA_VERSION;
  m.buffers.resize(1);
  const Quantiser q = choose_quantiser(b);
  BakedReport report;
  report.quantised = q.ok;
  report.step = q.ok ? q.step : 0;

  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  std::vector<int16_t> base_q;
  if (q.ok) {
    base_q = quantise(mesh.vertices, q);
    prim.attributes["POSITION"] = add_short3(m, base_q, V);
    m.extensionsUsed.push_back("KHR_mesh_quantization");
    m.extensionsRequired.push_back("KHR_mesh_quantization");
  } else {
    prim.attributes["POSITION"] = add_float_accessor(m, mesh.vertices.data(), V, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  }
  const MatX3f normals = mesh.has_normals() ? mesh.normals : per_vertex_normals(mesh.vertices, mesh.faces);
  prim.attributes["NORMAL"] = add_float_accessor(m, normals.data(), V, 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  std::vector<uint32_t> idx(mesh.faces.data(), mesh.faces.data() + 3 * mesh.num_faces());
  prim.indices = add_accessor(m, add_view(m, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());
  if (mesh.has_colors()) {
    std::vector<uint8_t> rgba(4 * V, 255);
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) rgba[4 * v + c] = mesh.colors(v, c);
    prim.attributes["COLOR_0"] = add_accessor(m, add_view(m, rgba.data(), rgba.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, V, true);
  }
  if (b.part_labels.size() > 0) {
    SPA_CHECK(b.part_labels.size() == V, "{}: {} part labels for {} vertices", path.string(), b.part_labels.size(), V);
    const std::vector<float> part(b.part_labels.data(), b.part_labels.data() + V);
    prim.attributes["_PART"] = add_float_accessor(m, part.data(), V, 1, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  }

  // Morph targets: key k minus the base, in the same units as the base positions.
  tinygltf::Value::Array names;
  for (int64_t k = 0; k < K; ++k) {
    int acc;
    if (q.ok) {
      std::vector<int16_t> d = quantise(b.keys[k], q);
      for (size_t i = 0; i < d.size(); ++i) d[i] = static_cast<int16_t>(d[i] - base_q[i]);
      acc = add_short3(m, d, V);
    } else {
      const MatX3f d = b.keys[k] - mesh.vertices;
      acc = add_float_accessor(m, d.data(), V, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    }
    prim.targets.push_back({{"POSITION", acc}});
    names.emplace_back(fmt::format("key_{}", k));
  }
  tinygltf::Mesh gm;
  gm.name = "avatar_baked";
  gm.primitives.push_back(prim);
  gm.weights.assign(K, 0.0);
  gm.weights[0] = 1.0;  // a static viewer shows the first key frame
  gm.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", tinygltf::Value(names)}});
  m.meshes.push_back(gm);

  tinygltf::Node node;
  node.name = "avatar_baked";
  node.mesh = 0;
  if (q.ok) {  // dequantisation: world = centre + step * units
    node.translation = {q.centre.x(), q.centre.y(), q.centre.z()};
    node.scale = {q.step, q.step, q.step};
  }
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  // Weights animation: at key k's time, target k has weight 1 and the others 0 (LINEAR in between).
  std::vector<float> times(b.times.begin(), b.times.end());
  std::vector<uint8_t> w(K * K, 0);
  for (int64_t k = 0; k < K; ++k) w[k * K + k] = 255;  // normalised unsigned byte: 255 = 1.0 exactly
  tinygltf::AnimationSampler s;
  s.input = add_float_accessor(m, times.data(), K, 1, 0, true);
  s.output = add_accessor(m, add_view(m, w.data(), w.size(), 0), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                          TINYGLTF_TYPE_SCALAR, w.size(), true);
  s.interpolation = "LINEAR";
  tinygltf::Animation anim;
  anim.name = b.name;
  anim.samplers.push_back(s);
  tinygltf::AnimationChannel c;
  c.sampler = 0;
  c.target_node = 0;
  c.target_path = "weights";
  anim.channels.push_back(c);
  m.animations.push_back(anim);

  write_file_atomic(path, [&](const fs::path& tmp) {
    tinygltf::TinyGLTF writer;
    SPA_CHECK(writer.WriteGltfSceneToFile(&m, tmp.string(), true, true, false, true), "cannot write glTF '{}'",
              path.string());
  });
  report.bytes = static_cast<int64_t>(fs::file_size(path));
  return report;
}

}  // namespace spa::exporter
