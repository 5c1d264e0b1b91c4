// Private to src/data: longest-edge bisection of a triangle mesh up to a target face count, with
// the linear stencil that expresses every new vertex in the original vertices (so per-frame
// positions, weights and normals of the body model carry over to the refined scan).
#pragma once
#include <array>
#include <utility>
#include <vector>

#include "spa/core/types.h"

namespace spa::synth::detail {

struct Refined {
  MatX3i faces;  // [F',3]
  // Per refined vertex: up to 3 (original vertex, weight) pairs, weights sum to 1. Original
  // vertices come first and map to themselves.
  std::vector<std::array<std::pair<int, float>, 3>> stencil;
  int64_t num_vertices() const { return static_cast<int64_t>(stencil.size()); }
  // [V',C] = stencil applied to rows of [V,C].
  template <class M>
  M apply(const M& original) const {
    M out(num_vertices(), original.cols());
    for (int64_t v = 0; v < num_vertices(); ++v) {
      out.row(v).setZero();
      for (const auto& [i, w] : stencil[static_cast<size_t>(v)])
        if (w != 0) out.row(v) += w * original.row(i);
    }
    return out;
  }
};

// Splits the longest edge (by length in `vertices`) until the mesh has at least target_faces
// faces; each split of an interior edge adds 2 faces. target_faces <= F returns the input.
Refined refine_longest_edges(const MatX3f& vertices, const MatX3i& faces, int64_t target_faces);

}  // namespace spa::synth::detail
