// Training an avatar end to end from a subject folder (docs/METHOD.md sections 2-7):
//   stage 0     LBSNet pre-training toward the body model's skinning weights
//   geometry    DeltaNet + LBSNet against each frame's scan (Chamfer, EMD, normal, regularisers),
//               with the (ref) staged start for the first stage1_steps steps
//   semantic    fixed (face, barycentric) samples of the body model fitted onto the template scan
//   autoencoder colour autoencoder on the subject's scan colours
//   appearance  per-point features through the frozen decoder, K-NN inverse-distance aggregation
// Output folder (rank 0 only in a data-parallel run): the avatar (avatar.json + avatar.npz, avatar/avatar.h), train_config.json (the
// resolved config), train_log.csv (loss terms per step), loss_curve.png, and while training
// checkpoint.pt (atomic, every checkpoint_every steps; removed when the avatar is written).
#pragma once
#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>

#include "spa/avatar/avatar.h"
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/dist/process_group.h"
#include "spa/train/loss_log.h"
#include "spa/train/train_options.h"

namespace spa::train {

// One finished step, for callers that report progress or stop a run (the Python bindings).
struct StepInfo {
  std::string stage;
  int64_t step = 0, stage_steps = 0;  // steps done in this stage, of stage_steps
  int64_t done = 0, total = 0;        // steps done over all stages, of total
  const LossRow* terms = nullptr;     // this step's loss terms
};

struct TrainRequest {
  fs::path subject;      // X-Humans-layout subject folder
  fs::path out;          // output folder (the avatar is written here)
  fs::path model_path;   // recorded in the config (the model itself is passed in)
  bool resume = false;   // continue from out/checkpoint.pt
  // `out` must be absent or an empty folder (core/fs.h require_new_or_empty_output_dir); resume
  // continues an earlier run there; force replaces an earlier spa train output there (a folder
  // with one of train_output_files(): the whole folder is removed once the inputs are checked).
  bool force = false;
  // Called after every step; returning false stops the run as stop_after does (a checkpoint is
  // written, TrainResult::completed is false, --resume continues it).
  std::function<bool(const StepInfo&)> on_step;
  // Data parallel (issue #17): every rank runs every stage; a step's batch of frames is split
  // across ranks and gradients are summed shard-weighted before each optimizer step; stages
  // without a batch of frames (stage 0, semantic) run the same on every rank and take rank 0's
  // result. Only rank 0 writes to `out`; the others read rank 0's checkpoint on --resume, so
  // any world size resumes any checkpoint. Null = one process.
  std::shared_ptr<dist::ProcessGroup> group;
};

// The files that mark a folder as spa train's output (finished: avatar.json; started: train_config.json,
// checkpoint.pt): what --resume continues and --force may replace.
const std::vector<std::string>& train_output_files();

struct TrainResult {
  bool completed = false;       // false when stopped by TrainOptions::stop_after or on_step
  int64_t steps_done = 0;       // over all stages
  int64_t steps_total = 0;
  double seconds = 0;           // training time over all runs (resumes included)
  avatar::Avatar avatar;        // set when completed
};

// Validates the inputs first (train frames exist, params match the model, scans are finite, the
// output is writable), then trains. Throws spa::Error with an actionable message on bad input.
TrainResult train_avatar(const body::SmplxModel& model, const TrainRequest& request, const TrainOptions& options);

}  // namespace spa::train
