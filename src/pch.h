// Precompiled header for the core library: LibTorch dominates compile time.
#pragma once
#include <torch/torch.h>
#include <Eigen/Dense>
#include <fmt/format.h>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>
