// Point-level accuracy of posed avatar points against scans (the training issue's report figure;
// meshed metrics live in eval/): Chamfer distance in mm (mean of the two directions' mean
// nearest-neighbour distances, not squared, docs/METHOD.md section 9) and normal consistency (mean
// |cos| between a point's normal and its nearest neighbour's, both directions averaged).
#pragma once
#include <vector>

#include "spa/avatar/avatar.h"
#include "spa/body/smplx_model.h"
#include "spa/core/types.h"
#include "spa/data/xhumans.h"

namespace spa::train {

struct PointMetrics {
  double cd_mm = 0, nc = 0;
};

// pred [N,3] + unit normals vs gt [M,3] + unit normals.
PointMetrics point_metrics(const MatX3f& pred, const MatX3f& pred_normals, const MatX3f& gt, const MatX3f& gt_normals);

struct SplitEvalOptions {
  int64_t samples = 10000;  // scan samples per frame; the avatar's points are subsampled to as many
  uint64_t seed = 0;
  int max_frames = 0;       // 0 = all frames of the split
};

struct SplitMetrics {
  PointMetrics avatar;  // posed avatar points vs scan samples, averaged over frames
  PointMetrics body;    // posed body model (the frame's own fit) vs the same scan samples
  int frames = 0;
};

// Poses the avatar to every frame's fit and compares with that frame's scan (world coordinates).
SplitMetrics evaluate_split(const avatar::Avatar& avatar, const body::SmplxModel& model,
                            const std::vector<data::FrameRef>& frames, const SplitEvalOptions& options = {});

}  // namespace spa::train
