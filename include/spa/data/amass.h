// AMASS / GRAB SMPL-X motion files (.npz; docs/METHOD.md section 11): trans (T,3), root_orient (T,3),
// pose_body (T,63), pose_hand (T,90, ABSOLUTE: the hand mean is not subtracted), pose_jaw (T,3),
// pose_eye (T,6), betas (nb,) or (T,nb), expression (T,ne) optional; or poses (T,165) instead of
// the split keys. AMASS's world is Z-up; ours (and X-Humans') is Y-up.
#pragma once
#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/data/scan_frame.h"

namespace spa::data {

// One B = 1 params per frame, in the Y-up world, hands relative to the model's hand mean.
// World change Q = rotation by -90 degrees about x: the root orientation becomes Q R, and since
// SMPL-X rotates about the pelvis joint J0 (not the origin), transl becomes Q (J0 + t) - J0.
std::vector<body::SmplxParams> read_amass_npz(const fs::path& path, const body::SmplxModel& model);
// The same as one [T] batch.
body::SmplxParams read_amass_sequence(const fs::path& path, const body::SmplxModel& model);

// Writes params [T] (Y-up, relative hands) as an AMASS SMPL-X npz (Z-up, absolute hands), with
// poses (T,165), mocap_frame_rate and num_betas as AMASS has them.
void write_amass_npz(const fs::path& path, const body::SmplxParams& params, const body::SmplxModel& model,
                     double fps = 30.0);

// A training frame whose scan is the body model posed by `params` (B = 1), with vertex normals.
ScanFrame body_model_frame(const body::SmplxParams& params, const body::SmplxModel& model, const std::string& take,
                           const std::string& frame_id);

}  // namespace spa::data
