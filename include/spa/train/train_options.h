// Training configuration (docs/METHOD.md sections 4-7): presets tiny | demo | cpu | paper, a JSON
// form of every field, and merge-patch inheritance (preset, then a user file, then flags).
// The resolved config is written next to every avatar so that a run can be reproduced.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/json.h"

namespace spa::train {

// Loss weights and switches (docs/METHOD.md section 4). Every term can be switched off to reproduce
// the ablation of the paper's Table 3 (w/o chamfer, EMD, normal, reg).
struct LossOptions {
  bool chamfer = true, emd = true, normal = true, lbs_reg = true, offset_reg = true;
  // "ref": per-scan-region weights of the authors' code (default); "paper": the uniform weights
  // of the paper (5000 / 5000 / 1 / 100).
  std::string mode = "ref";
  // paper mode
  double w_chamfer = 5000, w_emd = 5000, w_normal = 1, w_reg = 100;
  // ref mode, per region: body, face, left hand, right hand, eyes + mouth (data/regions.h)
  std::array<double, 5> region_chamfer{1e4, 2e4, 2e4, 2e4, 4e4};  // chamfer and EMD
  std::array<double, 5> region_normal{2, 4, 4, 4, 8};
  double ref_lbs_reg = 100, ref_offset_reg = 10;
  // (ref) squared distances in the EMD term; false: eq. (10) as printed (Euclidean).
  bool emd_squared = true;
  // Metres; 0 = every pair (the paper; `cpu` uses 0.05). Pairs of the EMD assignment farther
  // apart than this are left out of the EMD and normal terms. A bijection between the posed
  // template and a capture (holes, debris, skin that stretches with the pose) must carry the mass
  // the two do not share across the body: on bob 1 % of the pairs are 12-50 cm long, and their
  // pull on DeltaNet made the avatar worse than no offsets at all, even on its training frames
  // (docs/BENCHMARKS.md "EMD pairs across the body"). Scale it with the point spacing: the
  // median pair of two samplings is about one spacing (12 mm at 9,258 points on a body).
  double emd_max_distance = 0;
};

struct TrainOptions {
  std::string preset = "cpu";
  uint64_t seed = 0;
  int template_frame = 0;  // index into the train frames (ref: the first)

  // Geometry (sections 4-5).
  int64_t points = 8192;        // N points sampled per frame and step (template and target scan)
  int64_t batch = 2;            // frames per step
  int64_t stage0_steps = 300;   // LBSNet pre-training toward the model's weights
  double stage0_lr = 1e-3;
  int64_t stage1_steps = 100;   // staged start: LBSNet at undeformed points, detached skinning
  int64_t geometry_steps = 2000;  // total geometry steps (stage 1 included) ...
  double geometry_epochs = 0;   // ... or, when > 0, epochs of the train frames (paper: 100)
  double lr_delta = 5e-4, lr_lbs = 1e-4;
  LossOptions loss;
  Json delta_net = Json::object();  // patch over nn::DeltaNetOptions (JSON keys of nn)
  Json lbs_net = Json::object();    // patch over nn::LbsNetOptions
  Json color = Json::object();      // patch over nn::ColorAutoencoderOptions
  // Patch over geometry::EmdOptions. MSN's auction by default ((ref)'s choice): ours is near-exact
  // on well-matched sets but, on a posed template still far from its target (early training,
  // clothes), runs dry of candidates and costs ~3 s per step at 2 x 4,096 points vs milliseconds
  // (docs/BENCHMARKS.md, "EMD inside training"). {"method": "auction"} selects ours.
  Json emd = Json{{"method", "msn"}};

  // Semantic transfer (section 6).
  int64_t semantic_points = 8192;  // the avatar's N
  int64_t semantic_steps = 50;
  double semantic_lr = 1e-3;
  double semantic_chamfer = 2000, semantic_emd = 2000, semantic_start = 1;
  // Patch over geometry::EmdOptions for the semantic stage. Its two sets differ in area
  // distribution (body vs clothed scan), where our auction's candidate lists run dry and its global
  // fallback searches cost seconds per call at 4k points; MSN's auction, which (ref) uses
  // everywhere, is fast there, and this stage only needs the pull, not a bijection.
  Json semantic_emd_solver = Json{{"method", "msn"}};
  uint64_t semantic_seed = 0;      // fixed, so every subject gets the same (face, barycentric) pairs
  int64_t attribute_samples = 200000;  // dense scan samples for normals / colours of the points

  // Appearance (section 7).
  std::string color_autoencoder;    // optional: avatar folder whose colour decoder + encoder to reuse
  int64_t ae_steps = 500;           // autoencoder steps on the subject's scan colours
  int64_t ae_batch = 8192;
  double ae_lr = 1e-3, ae_latent_l2 = 1e-3;
  int64_t appearance_steps = 300;   // feature steps ...
  double appearance_epochs = 0;     // ... or, when > 0, epochs of the train frames (paper: 20)
  int64_t appearance_points = 8192; // scan points per frame and step
  int knn = 4;
  double lr_features = 1e-3, w_color = 10;

  // Run control.
  int64_t checkpoint_every = 100;   // steps (any stage); 0 = only at stage ends
  int64_t stop_after = -1;          // stop (as if killed) after this many steps in total (tests)
  int max_train_frames = 0;         // 0 = all
  // Part-aware point budget: the hands get this many times their area's share of the avatar's
  // points and of every scan sample (1 = the paper's uniform sampling; X-Avatar samples hands
  // densely too). Hands are ~3 % of the body's area, so at 8,192 points each hand has ~120.
  double hand_density = 1.0;
  // Bare hands as exact as the body model's: the hands' share of the LBS regulariser (body-model
  // vertices on the hands vs the model's weights) and of the offset regulariser (template samples
  // on the hands) is multiplied by these, so hand points keep the body model's skinning and stay
  // on its hand surface (1 = the paper's uniform terms; raise only for subjects without gloves).
  double hand_lbs_reg = 1.0, hand_offset_reg = 1.0;
  // Skinning of the hands: "lbsnet" (the paper: LBSNet everywhere), "body" (points on the body
  // model's hands take its own weights, avatar/body_skinning.h; DeltaNet still moves them) or
  // "auto": "body" when the template scan's hands lie at most bare_hand_distance (median, m) from
  // the posed body's, else "lbsnet" with hand_offset_reg 1 (gloves need their offsets). Training
  // resolves "auto" once, and the avatar's config records the outcome.
  std::string hand_skinning = "lbsnet";
  double bare_hand_distance = 0.003;
  // Garment points (train/garment_prior.h, issue #21): where the template scan is farther than
  // garment_distance from the body, garment_density x the body's point density of extra points,
  // seeded on the scan (0 = none, the paper's avatar). Their skinning target is the body's weights
  // diffused outwards (std at least garment_sigma; see garment_skinning), weighted garment_lbs in
  // the LBS regulariser;
  // garment_surface weighs a term that keeps the garment's posed neighbours at their template
  // distances (the sheet stays a surface). Far pieces under garment_min_area m^2 are ignored, and
  // so are islands of visible body under it that small (hidden with the rest: hidden_body_faces).
  double garment_density = 0, garment_distance = 0.02, garment_sigma = 0.06, garment_min_area = 0.002;
  double garment_lbs = 1.0, garment_surface = 1.0;
  // "fitted" (the harmonic weights, coupled as below, then fitted point by point to the training
  // scans: train/garment_skinning_fit.h), "harmonic" (the garment points at most garment_distance
  // + 1 cm from the body keep the diffused weights, the rest interpolate them along the garment)
  // or "diffused" (every garment point the diffused weights; the first rule measured):
  // GarmentOptions::skinning. Fitted measured best on two skirt subjects (docs/BENCHMARKS.md
  // "Garment points", docs/notes/garment-points.md), harmonic before it.
  std::string garment_skinning = "fitted";
  // harmonic and fitted: how far the garment follows the limbs beneath it, the blend (1 - c) harmonic +
  // c diffused (train/garment_coupling.h). -1 fits c to the training scans before training; a value
  // in [0, 1] fixes it. 0 (the harmonic weights alone): fitting helped the demo preset on one skirt
  // subject and did not at the cpu preset (docs/notes/garment-points.md).
  double garment_coupling = 0;
  // With garment points, body faces farther than garment_hide_distance (m) from the template scan
  // are hidden under the garment (hidden_body_faces) and get no body points: the budget goes to
  // the visible body. 0 keeps them.
  double garment_hide_distance = 0.03;
  // Partial scans (geometry/open_boundary.h): with scan_holes, an avatar point whose closest
  // point on its training scan lies on the scan's open boundary (a hole's rim: soles cut at the
  // floor, unseen faces) and is farther than scan_hole_distance (m) gets no avatar-to-scan pull
  // that step (Chamfer, EMD and normal terms); the scan-to-avatar Chamfer term still applies.
  bool scan_holes = false;
  double scan_hole_distance = 0.002;
  // The body model's pose correctives (posedirs) added to the points after skinning, relative to
  // the template pose (avatar/body_correctives.h); DeltaNet learns the rest. false: the paper.
  bool body_correctives = false;
  // Which scan folder of the subject to train from (data::XHumansOptions): auto | pkl | ply | obj.
  std::string mesh_format = "auto";

  Json to_json() const;
  // Fields absent from j keep their current values; unknown keys are an error naming them.
  void apply_json(const Json& j, const std::string& what);
  // A preset by name: tiny | demo | cpu | paper; unknown names list the valid ones.
  static TrainOptions preset_options(const std::string& name);
  static std::vector<std::string> preset_names();
  // The preset (flag if non-empty, else the config's "preset", else "cpu"), then the config
  // file's keys on top (merge-patch order: preset < file < command-line flags set by the caller).
  static TrainOptions resolve(const std::string& preset_flag, const Json& config, const std::string& what);
};

}  // namespace spa::train
