// Precompiled header of the Python module: LibTorch and pybind11 dominate its compile time.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <torch/torch.h>
#include <string>
#include <vector>
