// An independent glTF evaluator for the export tests: reads a .glb with tinygltf and computes
// what a player shows at key frame k (skinning with the animated node hierarchy, or morph
// targets with the animated weights), from the file alone and the glTF 2.0 rules.
#pragma once
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <string>

#include "spa/core/types.h"

namespace spa::test {

tinygltf::Model load_glb(const std::string& path);

// Vertex positions of the (single) skinned primitive with every animated node at key frame k.
MatX3f skinned_frame(const tinygltf::Model& m, int k);

// Vertex positions of the (single) morphed primitive with the weights of key k, in world units
// (the mesh node's transform applied: it dequantises int16 positions).
MatX3f morphed_frame(const tinygltf::Model& m, int k);

// The animation's key times (its first sampler's input).
std::vector<float> key_times(const tinygltf::Model& m);

}  // namespace spa::test
