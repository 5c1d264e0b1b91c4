// Conversions between NumPy arrays and LibTorch tensors (the only io header that needs LibTorch).
#pragma once
#include <torch/torch.h>

#include "spa/io/npy.h"

namespace spa::io {

// A contiguous CPU tensor with the array's shape, in C order. dtype: f4 -> float32, f8 -> float64,
// i1/i2/i4/i8 -> int8/16/32/64, u1 -> uint8, b1 -> bool; u2 -> int32 and u4/u8 -> int64 (LibTorch
// has no wider unsigned types; a u8 value above INT64_MAX throws). Big-endian and Fortran-order
// arrays are converted.
torch::Tensor npy_to_tensor(const NpyArray& a);

// The array for `t` (moved to CPU, made contiguous): float32 -> <f4, float64 -> <f8,
// int8/16/32/64 -> i1/i2/i4/i8, uint8 -> |u1, bool -> |b1; other dtypes throw.
NpyArray tensor_to_npy(const torch::Tensor& t);

}  // namespace spa::io
