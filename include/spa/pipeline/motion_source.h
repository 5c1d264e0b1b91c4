// Motion input for animate / eval / pose: an X-Humans take folder (or a split folder holding
// takes), a folder of SMPL-X params files (.json / .pkl / .npz, name order), a GRAB / AMASS SMPL-X
// .npz sequence, or one SMPL-X params file (.pkl / .json / .npz).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"

namespace spa::pipeline {

struct MotionFrame {
  std::string name;          // "Take1/00012", "frame_00003", or the params file's stem
  body::SmplxParams params;  // B = 1, X-Humans conventions (Y-up, hands relative to the mean)
  fs::path scan;             // the frame's ground-truth scan when the source has one, else empty
};

// Frame range "A:B" (B exclusive, either side may be empty; "" = all). Throws on a malformed range.
struct FrameRange {
  int64_t first = 0, last = -1;  // last < 0: to the end
  static FrameRange parse(const std::string& text);
};

// True when `source` is a sequence (a folder, or an .npz without the X-Humans params keys, i.e.
// AMASS / GRAB), false for one params file.
bool is_motion_sequence(const fs::path& source);

// Frames per second of the source: an AMASS / GRAB .npz's mocap_frame_rate (or mocap_framerate)
// when it has one, else `fallback` (X-Humans takes and params files carry no rate).
double motion_frame_rate(const fs::path& source, double fallback = 30.0);

// Reads the motion; throws spa::Error naming the source if it is missing, empty or unreadable.
std::vector<MotionFrame> load_motion(const fs::path& source, const body::SmplxModel& model,
                                     const FrameRange& range = {});

}  // namespace spa::pipeline
