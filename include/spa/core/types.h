// Eigen aliases used across the library. Row-major N x 3 so each row is one contiguous point
// (x, y, z): a MatX3f maps onto a [N,3] torch tensor without copying (spa/core/torch_eigen.h).
#pragma once
#include <Eigen/Core>
#include <cstdint>

namespace spa {

using MatX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatX2f = Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor>;
using MatX3i = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatX3u8 = Eigen::Matrix<uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using VecXf = Eigen::VectorXf;
using VecXi = Eigen::Matrix<int32_t, Eigen::Dynamic, 1>;

}  // namespace spa
