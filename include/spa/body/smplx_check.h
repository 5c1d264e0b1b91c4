// The one validator of SMPL-X model arrays (shapes, dtypes, values), without LibTorch: spa-cli's
// SmplxModel and the `spa` front's SmplxEigen both run it, so a bad file gives one message.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "spa/io/npy.h"

namespace spa::body {

// A read-only view of one array, C order, native byte order.
struct ArrayView {
  char kind = '?';            // 'f' float, 'i' signed, 'u' unsigned integer, 'b' bool, '?' other
  int bytes = 0;              // per element
  std::string dtype;          // numpy's name, for errors: "float64", "int32", "bool", ...
  std::vector<int64_t> shape;
  const void* data = nullptr;
  std::shared_ptr<const void> keep;  // owns a converted copy when the source could not be viewed

  int64_t numel() const;
  double at(int64_t i) const;  // element i as a double (kinds f, i, u, b)
  int64_t index_at(int64_t i) const;
};
using ArrayViews = std::map<std::string, ArrayView>;

// A view of `a` (a C-order copy when it is Fortran-ordered or big-endian). `a` must outlive it.
ArrayView view_npy(const io::NpyArray& a);

// What the arrays hold once checked.
struct SmplxLayout {
  std::string layout;  // "v1.1", "v1.0", or "v1.x-like (...)" with the counts
  int64_t V = 0, F = 0, L = 0;
  int64_t components = 0;  // shapedirs' last axis (shape + expression)
  int64_t ns = 0, nx_start = 0, nx = 0;  // shape directions, where expression starts, how many
  int64_t num_betas = 0, num_expression = 0;  // used by default (at most 10)
  int64_t hand_components = 0;
  std::vector<int> parents;  // [55]
};

// Every check a model file gets; throws naming the source, key, expected and actual shape/dtype.
SmplxLayout check_smplx_arrays(const ArrayViews& arrays, const std::string& source);

// The 21 extra vertex joints of the smplx package (VertexJointSelector, vertex_ids['smplx']):
// nose, eyes, ears, big toes, small toes, heels, then the finger tips of the left and right hand
// (thumb, index, middle, ring, pinky). They index the real 10475-vertex topology only.
constexpr int64_t kRealSmplxVertices = 10475;
extern const std::vector<int64_t> kExtraVertexIds;

}  // namespace spa::body
