// The arrays of an SMPL-X model file (.npz or .pkl), without LibTorch: the one reader behind
// SmplxModel::load and SmplxEigen::load.
#pragma once
#include "spa/core/fs.h"
#include "spa/io/npz.h"

namespace spa::body {

// Numeric arrays by key; object arrays (npz) and pickled metadata (strings, bs_style, ...) are
// left out. The pickle reader turns numpy arrays, scipy sparse matrices (J_regressor) and chumpy
// arrays into plain arrays. Throws naming the file when it is missing, unreadable or of another type.
io::NpzMap read_smplx_file(const fs::path& path);

}  // namespace spa::body
