// Internal to spa/export: appending binary data to a tinygltf model's single buffer.
#pragma once
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <vector>

namespace spa::exporter::detail {

// Appends raw bytes to buffer 0 (4-byte aligned) and returns a new buffer view index; target 0
// for data that is not a vertex attribute or index (animation, inverse bind matrices), stride 0
// for tightly packed elements.
inline int add_view(tinygltf::Model& m, const void* data, size_t bytes, int target, size_t stride = 0) {
  if (m.buffers.empty()) m.buffers.resize(1);
  auto& buf = m.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);
  const size_t offset = buf.size();
  buf.resize(offset + bytes);
  std::memcpy(buf.data() + offset, data, bytes);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = offset;
  v.byteLength = bytes;
  if (target) v.target = target;
  if (stride) v.byteStride = stride;
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size() - 1);
}

inline int add_accessor(tinygltf::Model& m, int view, int component, int type, size_t count, bool normalized = false) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.normalized = normalized;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

// A tightly packed float accessor with min / max (glTF requires them for POSITION and animation input).
inline int add_float_accessor(tinygltf::Model& m, const float* data, size_t count, int comps, int target,
                              bool with_bounds) {
  const int type = comps == 1 ? TINYGLTF_TYPE_SCALAR : comps == 3 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4;
  const int acc = add_accessor(m, add_view(m, data, count * comps * sizeof(float), target),
                               TINYGLTF_COMPONENT_TYPE_FLOAT, type, count);
  if (with_bounds && count > 0) {
    std::vector<double> lo(data, data + comps), hi(data, data + comps);
    for (size_t i = 0; i < count; ++i)
      for (int c = 0; c < comps; ++c) {
        lo[c] = std::min<double>(lo[c], data[i * comps + c]);
        hi[c] = std::max<double>(hi[c], data[i * comps + c]);
      }
    m.accessors[acc].minValues = lo;
    m.accessors[acc].maxValues = hi;
  }
  return acc;
}

}  // namespace spa::exporter::detail
