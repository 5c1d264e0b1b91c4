// A trained avatar (docs/METHOD.md sections 2-7): N semantic oriented points in template space with a
// part label and an appearance feature each, the two deformation networks, the frozen colour
// decoder, and everything needed to pose it with a body model of the same layout.
//
// On disk an avatar is a folder (format "spa-avatar", version kAvatarFormatVersion):
//   AVATAR/avatar.json  format, version, counts, body fingerprint, network options, the resolved
//                       training config, provenance, and the size + FNV-1a hash of avatar.npz
//   AVATAR/avatar.npz   float32 / int64 arrays, loadable with numpy:
//     points [N,3], normals [N,3], labels [N] (part ids, body/parts.h), features [N,C],
//     face_ids [N], barycentrics [N,3] (where each point was sampled on the body model: the shared
//     index order that composition relies on), A_template [J,4,4], mean_betas [nb],
//     template_expression [ne], template_body_pose [63] (the template frame's pose, for reference),
//     delta_net/<param>, lbs_net/<param>, color_decoder/<param> (state dicts, PyTorch names)
// Each file is written atomically, avatar.npz first; avatar.json (written last) records the npz's
// hash, so a folder left half-updated by a crash is detected on load.
// Letters: N points, J bones (55), C feature channels (16).
#pragma once
#include <torch/torch.h>

#include <string>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/nn/color_autoencoder.h"
#include "spa/nn/delta_net.h"
#include "spa/nn/lbs_net.h"
#include "spa/nn/module_io.h"
#include "spa/io/npz.h"

namespace spa::avatar {

constexpr int kAvatarFormatVersion = 1;
constexpr const char* kAvatarFormatName = "spa-avatar";

// What identifies a body model layout: an avatar only poses correctly with the model it was
// trained on (same vertices, faces and rest shape).
struct BodyFingerprint {
  int64_t num_vertices = 0, num_faces = 0, num_joints = 0, num_betas = 0, num_expression = 0;
  std::string v_template_hash;  // FNV-1a 64 of the float32 v_template bytes, hex
  std::string shape_hash;       // the same of shapedirs and J_regressor (empty in older files: not checked)

  static BodyFingerprint of(const body::SmplxModel& model);
  Json to_json() const;
  static BodyFingerprint from_json(const Json& j, const std::string& what);
  // Throws spa::Error naming both sides when the layouts differ; `what` names the avatar.
  void check_matches(const BodyFingerprint& model, const std::string& what) const;
};

struct Provenance {
  std::string subject;      // subject folder the avatar was trained on
  std::string git_commit;   // spa source revision ("unknown" outside a git checkout)
  std::string spa_version;
  std::string created_utc;  // ISO 8601
  uint64_t seed = 0;
  double train_seconds = 0;
  Json to_json() const;
  static Provenance from_json(const Json& j);
  // Fills git_commit, spa_version and created_utc for the running binary.
  static Provenance current();
};

class Avatar {
 public:
  torch::Tensor points;        // [N,3] template space (translation removed), metres
  torch::Tensor normals;       // [N,3] unit
  torch::Tensor labels;        // [N] int64 part id 0..7
  torch::Tensor features;      // [N,C] appearance features (decoded by color_decoder)
  torch::Tensor face_ids;      // [N] int64 body-model face each point was sampled on; -1: a garment point (seeded on the scan)
  torch::Tensor barycentrics;  // [N,3]
  torch::Tensor A_template;    // [J,4,4] template-frame bone transforms (rest-relative)
  torch::Tensor mean_betas;    // [nb]
  torch::Tensor template_expression;  // [ne]
  torch::Tensor template_body_pose;   // [63]

  nn::DeltaNetOptions delta_net_options;
  nn::LbsNetOptions lbs_net_options;
  nn::ColorAutoencoderOptions color_options;
  std::vector<int> lbs_parents;  // [J] kinematic tree LBSNet's hierarchical softmax walks
  nn::DeltaNet delta_net{nullptr};
  nn::LbsNet lbs_net{nullptr};
  nn::ColorDecoder color_decoder{nullptr};

  BodyFingerprint body;
  Json config = Json::object();  // resolved training config
  Provenance provenance;

  int64_t num_points() const { return points.defined() ? points.size(0) : 0; }
  // Its training config's hand_skinning is "body": hand points take the body model's weights
  // (body_skinning.h); absent in older avatars (LBSNet everywhere).
  bool body_hand_skinning() const { return config.is_object() && config.value("hand_skinning", "lbsnet") == "body"; }
  // Throws if shapes disagree with each other (used before save and after load).
  void validate(const std::string& what) const;
  // Writes the folder (see the file comment). Creates it if needed; other files in it are kept.
  void save(const fs::path& dir) const;
  // Reads a folder written by save(). Unknown format names or versions, missing keys, shape
  // mismatches and a corrupt npz throw spa::Error naming the file.
  static Avatar load(const fs::path& dir);
  // Moves tensors and networks (for inference on another device).
  void to(torch::Device device);
};

// Tensors of one network from an npz map: keys "<prefix><name>" -> name.
nn::TensorMap module_arrays(const io::NpzMap& arrays, const std::string& prefix);

}  // namespace spa::avatar
