// Training checkpoints: one file (LibTorch archive) holding everything a resumed run needs to
// continue exactly where the interrupted one stopped: stage and step, the networks, the current
// stage's optimizer state (Adam moments), learned tensors (semantic points, features), the
// resolved config and the loss log. Written atomically (temporary file + rename).
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "spa/core/fs.h"
#include "spa/core/json.h"

namespace spa::train {

struct CheckpointState {
  int stage = 0;      // next stage to run
  int64_t step = 0;   // steps of that stage already done
  Json options;       // resolved TrainOptions::to_json()
  std::string log_csv;
  double seconds = 0;  // training time so far
  std::map<std::string, torch::nn::Module*> modules;  // written (save) / filled (read)
  std::map<std::string, torch::Tensor> tensors;
  torch::optim::Optimizer* optimizer = nullptr;  // written when set
  bool has_optimizer = false;                    // set by read_checkpoint
};

void write_checkpoint(const fs::path& path, const CheckpointState& state);
// Reads meta, tensors and module weights into `modules` (same names as when written).
CheckpointState read_checkpoint(const fs::path& path, const std::map<std::string, torch::nn::Module*>& modules);
// Loads the optimizer state saved with the checkpoint into `optimizer` (same parameter layout).
void load_optimizer(const fs::path& path, torch::optim::Optimizer& optimizer);

}  // namespace spa::train
