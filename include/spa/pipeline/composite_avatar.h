// Avatars as sets of components, so that a composed avatar (virtual try-on, docs/METHOD.md section 10)
// animates like any other: each component's points are posed by its geometry source's networks
// and bone transforms, coloured by its appearance source's features and decoder, and the posed
// sets are joined. A plain avatar is one component holding all its points.
//
// A composed avatar is a folder: composition.json (format "spa-composed-avatar", version 1, the
// parts and mode) and the two source avatars copied under sources/base and sources/donor, so it
// stays valid when the originals move or are retrained.
#pragma once
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "spa/avatar/avatar.h"
#include "spa/body/smplx_model.h"
#include "spa/core/json.h"

namespace spa::pipeline {

constexpr const char* kComposedFormatName = "spa-composed-avatar";
constexpr int kComposedFormatVersion = 1;

struct AvatarComponent {
  std::shared_ptr<const avatar::Avatar> geometry;    // poses the points (networks, bones, positions)
  std::shared_ptr<const avatar::Avatar> appearance;  // features + decoder that colour them
  torch::Tensor indices;                             // [n] int64 point indices (shared index order)
};

struct CompositeAvatar {
  fs::path root;
  std::vector<AvatarComponent> components;
  Json description;  // composition.json for composed avatars, {} for plain ones
  bool composed() const { return !description.empty(); }
  // The body model path recorded at training time (config "model"), for verbs without --model.
  fs::path model_path() const;
  int64_t num_points() const;
  // Loads `model_path` (empty: the recorded one) and checks it against every component's body
  // fingerprint: a clear error, before any work, when the avatar was trained on another model.
  body::SmplxModel load_body_model(const fs::path& model_path = {}) const;
};

// Loads a plain avatar folder (avatar.json) or a composed one (composition.json).
CompositeAvatar load_avatar_any(const fs::path& dir);

enum class ComposeMode { Texture, Points };
ComposeMode parse_compose_mode(const std::string& text);

// Builds the composed avatar `out` from `base` with parts `parts` (body/parts.h ids) taken from
// `donor`: Texture swaps only the appearance of those parts (the base's geometry, coloured by the
// donor's features at the same point indices); Points swaps the donor's points, normals and
// features of those parts (posed by the donor's own networks). Throws if the avatars come from
// different body models or have incompatible point layouts (Texture needs the same N and sample faces).
// `out` must be absent or an empty folder; with `force`, an earlier composed avatar there (a folder
// with composition.json) is replaced once the new one is complete; any other folder is refused
// (core/fs.h require_new_or_empty_output_dir).
void compose_avatars(const fs::path& base, const fs::path& donor, const std::vector<int>& parts, ComposeMode mode,
                     const fs::path& out, bool force = false);

// The file that marks a folder as a composed avatar (what compose --force may replace).
inline const std::vector<std::string>& composed_avatar_files() {
  static const std::vector<std::string> files = {"composition.json"};
  return files;
}

// One pose of a composite avatar, joined over its components. Letters: N posed points.
struct PosedComposite {
  MatX3f points, normals;  // [N,3] world (translation added), unit normals
  MatX3f colors;           // [N,3] 0..1, decoded by each component's appearance decoder
  VecXi labels;            // [N] part ids
  std::vector<uint8_t> garment;  // [N] 1: a garment point (seeded on the scan, face id -1)
};
PosedComposite pose_composite(const CompositeAvatar& avatar, const body::SmplxModel& model,
                              const body::SmplxParams& params /* B = 1 */);

}  // namespace spa::pipeline
