// Saving and loading a module's parameters and buffers by name (so the avatar file can hold the
// networks). Shapes are checked against the module on load; errors name the source, the key and
// both shapes.
#pragma once
#include <torch/nn/module.h>
#include <torch/types.h>

#include <iosfwd>
#include <map>
#include <string>

namespace spa::nn {

using TensorMap = std::map<std::string, torch::Tensor>;

// Detached CPU copies of every named parameter and buffer ("mlp.lin0.weight_v", ...).
TensorMap module_state(const torch::nn::Module& module);
// Copies `state` into the module (on the module's device). Every module key must be present with
// the same shape; extra keys are an error too (they mean the file was written by another layout).
void load_module_state(torch::nn::Module& module, const TensorMap& state, const std::string& source);

// torch::serialize archive of module_state, to a stream.
void save_module_state(const torch::nn::Module& module, std::ostream& out);
void load_module_state(torch::nn::Module& module, std::istream& in, const std::string& source);

}  // namespace spa::nn
