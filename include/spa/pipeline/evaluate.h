// Evaluation against ground-truth scans (docs/METHOD.md section 9, paper section 4): for every frame of
// a split, animate the avatar, mesh it and compare with the scan (CD, CD-MAX, NC, volumetric IoU
// and the authors' bounding-box IoU) over All / Hands / Face; plus two reference rows per frame:
// the posed SMPL-X body alone (what the avatar must beat) and the scan's own points meshed by the
// same mesher (the mesher's error: the best any point avatar can do).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "spa/core/json.h"
#include "spa/data/xhumans.h"
#include "spa/eval/surface_metrics.h"
#include "spa/pipeline/animate.h"

namespace spa::pipeline {

struct EvalOptions {
  std::string split = "test";  // train | test
  FrameRange range;
  mesh::MesherOptions mesher;
  eval::MetricOptions metrics;
  bool baselines = true;       // also evaluate the SMPL-X body and the meshed scan points
  int64_t scan_points = 0;     // points sampled from the scan for the upper-bar row (0 = avatar's N)
  // When set, each frame's avatar and scan-points meshes are written here as
  // <take>_<frame>.<method>.ply, to look at what the figures measure (spa eval --meshes).
  fs::path mesh_dir;
  bool drop_strays = true;  // AnimateOptions::drop_strays for the avatar's meshes
  // Sharding over processes (spa eval --dist): the selected frames split into `shards`
  // contiguous blocks, this process evaluating block `shard`; concatenating the blocks' rows in
  // shard order gives the rows of one process (each frame's metrics depend on that frame only).
  int shard = 0, shards = 1;
};

struct EvalRow {
  std::string frame, method, region;  // method: avatar | smplx | scan-points; region: all | hands | face
  eval::SurfaceMetrics metrics;
  double seconds = 0;                 // inference time of the method for this frame (pose + mesh + colour)
  // Pieces of the method's mesh apart from its largest (by area) that lie in the region (most of
  // their area's face centres inside the region's mask; all: every one): a detached finger is one.
  int64_t detached = 0;
  // How novel the frame's pose is: mean body-joint rotation to the nearest pose of the subject's
  // train split, in degrees (body/pose_distance.h; 0 for a training frame; -1: no train split).
  double train_pose_deg = -1;
};

struct EvalReport {
  std::vector<EvalRow> rows;
  double train_seconds = 0;  // from the avatar's provenance
  std::string markdown;      // the mean table
};

EvalReport evaluate_avatar(const CompositeAvatar& avatar, const body::SmplxModel& model, const data::XHumansSubject& subject,
                           const EvalOptions& options);

// metrics.json's content: {"rows": [{frame, method, region, cd_mm, ..., seconds, iou_cells}],
// "train_seconds"} (the Python bindings return it as a dict).
Json eval_report_json(const EvalReport& report);
// The rows back from eval_report_json's "rows" (for merging shards); throws spa::Error naming
// `what` and the missing or mistyped field.
std::vector<EvalRow> eval_rows_from_json(const Json& rows, const std::string& what);

// Writes per_frame.csv, metrics.md and metrics.json into out (atomically each).
void write_eval_report(const EvalReport& report, const fs::path& out);

// The mean table in markdown: one row per method, columns per region.
std::string mean_table_markdown(const std::vector<EvalRow>& rows, double train_seconds);

}  // namespace spa::pipeline
