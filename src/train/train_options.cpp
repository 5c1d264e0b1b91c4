#include "spa/train/train_options.h"

#include <fmt/ranges.h>

#include <cmath>
#include <set>

#include "spa/core/error.h"

namespace spa::train {

// One list of (key, member) drives both directions (core/json.h SPA_JSON_*), so JSON and struct
// cannot drift apart.
#define SPA_TRAIN_FIELDS(X)                                                                       \
  X(preset) X(seed) X(template_frame) X(points) X(batch) X(stage0_steps) X(stage0_lr)              \
  X(stage1_steps) X(geometry_steps) X(geometry_epochs) X(lr_delta) X(lr_lbs) X(delta_net)          \
  X(lbs_net) X(color) X(emd) X(semantic_points) X(semantic_steps) X(semantic_lr)                   \
  X(semantic_chamfer) X(semantic_emd) X(semantic_emd_solver) X(semantic_start) X(semantic_seed) X(attribute_samples)      \
  X(color_autoencoder) X(ae_steps) X(ae_batch) X(ae_lr) X(ae_latent_l2) X(appearance_steps)        \
  X(appearance_epochs) X(appearance_points) X(knn) X(lr_features) X(w_color) X(checkpoint_every)   \
  X(stop_after) X(max_train_frames) X(mesh_format) X(hand_density) X(hand_lbs_reg) X(hand_offset_reg) X(hand_skinning) X(bare_hand_distance) \
  X(garment_density) X(garment_distance) X(garment_sigma) X(garment_min_area) X(garment_lbs) X(garment_surface) X(garment_hide_distance) X(garment_skinning) X(garment_coupling) \
  X(scan_holes) X(scan_hole_distance) X(body_correctives)

#define SPA_LOSS_FIELDS(X)                                                                        \
  X(chamfer) X(emd) X(normal) X(lbs_reg) X(offset_reg) X(mode) X(w_chamfer) X(w_emd) X(w_normal)  \
  X(w_reg) X(region_chamfer) X(region_normal) X(ref_lbs_reg) X(ref_offset_reg) X(emd_squared) X(emd_max_distance)

Json TrainOptions::to_json() const {
  Json j = Json::object(), l = Json::object();
  SPA_JSON_WRITE(SPA_TRAIN_FIELDS, *this, j);
  SPA_JSON_WRITE(SPA_LOSS_FIELDS, loss, l);
  j["loss"] = l;
  return j;
}

void TrainOptions::apply_json(const Json& j, const std::string& what) {
  SPA_CHECK(j.is_object(), "{}: a training config must be a JSON object", what);
  std::set<std::string> known{"loss"};
  for (const auto& k : SPA_JSON_KEYS(SPA_TRAIN_FIELDS)) known.insert(k);
  for (const auto& [k, v] : j.items())
    SPA_CHECK(known.count(k), "{}: unknown config key '{}' (valid keys: {})", what, k, fmt::join(known, ", "));
  // "preset" is only recorded here: the caller picks the preset first (TrainOptions::resolve).
  SPA_JSON_READ(SPA_TRAIN_FIELDS, j, *this, what);
  if (j.contains("loss")) {
    const Json& l = j.at("loss");
    SPA_CHECK(l.is_object(), "{}: 'loss' must be an object", what);
    const auto lk_list = SPA_JSON_KEYS(SPA_LOSS_FIELDS);
    const std::set<std::string> lk(lk_list.begin(), lk_list.end());
    for (const auto& [k, v] : l.items())
      SPA_CHECK(lk.count(k), "{}: unknown key 'loss.{}' (valid keys: {})", what, k, fmt::join(lk, ", "));
    SPA_JSON_READ(SPA_LOSS_FIELDS, l, loss, what + " [loss]");
  }
  SPA_CHECK(loss.mode == "ref" || loss.mode == "paper", "{}: loss.mode is '{}', expected 'ref' or 'paper'", what,
            loss.mode);
  SPA_CHECK(points > 0 && batch > 0 && semantic_points > 0 && knn > 0,
            "{}: points ({}), batch ({}), semantic_points ({}) and knn ({}) must be positive", what, points, batch,
            semantic_points, knn);
  SPA_CHECK(stage0_steps >= 0 && geometry_steps >= 0 && semantic_steps >= 0 && ae_steps >= 0 &&
                appearance_steps >= 0 && stage1_steps >= 0,
            "{}: step counts must not be negative", what);
  SPA_CHECK(garment_density >= 0 && garment_distance > 0 && garment_sigma > 0 && garment_min_area >= 0 &&
                garment_lbs >= 0 && garment_surface >= 0,
            "{}: garment_density ({}), garment_min_area ({}), garment_lbs ({}) and garment_surface ({}) must be >= 0, "
            "garment_distance ({}) and garment_sigma ({}) > 0", what, garment_density, garment_min_area, garment_lbs,
            garment_surface, garment_distance, garment_sigma);
  SPA_CHECK(garment_skinning == "diffused" || garment_skinning == "harmonic" || garment_skinning == "fitted",
            "{}: garment_skinning = '{}': valid values are 'diffused', 'harmonic' and 'fitted'", what, garment_skinning);
  SPA_CHECK(garment_coupling == -1 || (garment_coupling >= 0 && garment_coupling <= 1),
            "{}: garment_coupling is {}, expected -1 (fitted to the training scans) or a blend in [0, 1]", what,
            garment_coupling);
  SPA_CHECK(garment_hide_distance >= 0 && std::isfinite(garment_hide_distance),
            "{}: garment_hide_distance is {}, expected a distance >= 0 (m; 0 keeps body points under garments)", what,
            garment_hide_distance);
  SPA_CHECK(scan_hole_distance >= 0 && std::isfinite(scan_hole_distance),
            "{}: scan_hole_distance is {}, expected a distance >= 0 (m)", what, scan_hole_distance);
  SPA_CHECK(loss.emd_max_distance >= 0 && std::isfinite(loss.emd_max_distance),
            "{}: loss.emd_max_distance is {}, expected a distance >= 0 (m; 0 keeps every EMD pair)", what,
            loss.emd_max_distance);
}

TrainOptions TrainOptions::resolve(const std::string& preset_flag, const Json& config, const std::string& what) {
  std::string name = preset_flag;
  if (name.empty()) name = json_get<std::string>(config, "preset", "cpu");
  TrainOptions o = preset_options(name);
  if (config.is_object() && !config.empty()) {
    Json c = config;
    c["preset"] = name;
    o.apply_json(c, what);
  }
  return o;
}

std::vector<std::string> TrainOptions::preset_names() { return {"tiny", "demo", "cpu", "paper"}; }

TrainOptions TrainOptions::preset_options(const std::string& name) {
  TrainOptions o;
  o.preset = name;
  if (name == "paper") {
    // The authors' numbers (paper section 3.5, (ref) code): full network sizes from nn's defaults.
    o.points = 51200;
    o.batch = 8;
    o.stage0_steps = 2000;
    o.stage1_steps = 100;
    o.geometry_epochs = 100;
    o.semantic_points = 51200;
    o.ae_steps = 5000;
    o.appearance_epochs = 20;
    o.appearance_points = 51200;
    o.checkpoint_every = 200;
  } else if (name == "cpu") {
    // First measured on the demo subject with MSN's EMD solver and 16,384 points (a87b3dc,
    // docs/notes/presets-early.md): 26 min on 2 cores (geometry 1.3-1.4 steps/s), test CD 1.07 mm vs
    // 1.88 for `demo` and 9.08 for the body. With our auction (below) geometry runs 0.85 steps/s;
    // the preset's current figures: docs/BENCHMARKS.md "cpu preset".
    o.points = 8192;
    o.batch = 2;
    o.stage0_steps = 300;
    o.stage1_steps = 100;
    o.geometry_steps = 1500;
    o.delta_net = Json{{"width", 256}, {"output_init_scale", 0.01}};
    o.semantic_points = 16384;
    o.ae_steps = 500;
    o.appearance_steps = 300;
    o.appearance_points = 8192;
    o.checkpoint_every = 100;
    // Our bijective auction instead of MSN's (the authors'): on both synthetic subjects it cut the
    // hands' CD by 31-38 % for +1-5 % whole-body CD, at 1.6x the training time (BENCHMARKS "EMD at
    // the cpu preset"). eps_final 0.03 measured as good as 0.001 there, and 8 % faster.
    o.emd = Json{{"method", "auction"}, {"eps_final", 0.03}};
    // Bare hands (issue #16, BENCHMARKS "Hands"): hands sampled 4x denser with the body's density
    // kept (8,192 + 1,066 points), bare hands skinned by the body model and held on it, and the
    // offset regulariser raised to the Chamfer term's scale (the authors' 10 on m^2 is ~1e-5 of the
    // loss, and DeltaNet's offsets overfit the training poses). Measured on two subjects of two
    // body models against the paper's settings: hands CD 1.52 -> 0.56 and 1.41 -> 0.78 mm, no
    // detached hand piece (5.5 and 2.8 per frame before), whole-body CD 1.02 -> 1.01 and 2.61 ->
    // 2.22 mm, NC 0.9834 -> 0.9850 and 0.9664 -> 0.9710.
    o.points = 9258;
    o.semantic_points = 18516;
    o.hand_density = 4;
    o.hand_skinning = "auto";
    o.hand_offset_reg = 100;
    o.loss.ref_offset_reg = 10000;
    // The body model's pose correctives under DeltaNet (avatar/body_correctives.h, 0014a2a):
    // on the foreign subject, whose test poses bend the knees to 97 degrees against 32 in training,
    // CD 2.22-2.26 -> 2.16 mm, hands 0.78-0.80 -> 0.58 (its floor 0.57), face 1.13-1.36 -> 1.03,
    // NC unchanged (0.9702); alice unchanged (CD 1.01, NC 0.9851). BENCHMARKS "Hands".
    o.body_correctives = true;
    // EMD pairs longer than 5 cm (6 % of them at 9,258 points, where the median pair is 12 mm) out
    // of the EMD and normal terms (8bfe156): a capture's holes and debris made the bijection
    // carry mass across the body and DeltaNet followed. On the two subjects, 12 test frames: CD
    // 2.16 -> 1.70 and 1.01 -> 0.85 mm, NC 0.9702 -> 0.9737 and 0.9851 -> 0.9860 (BENCHMARKS
    // "EMD pairs across the body").
    o.loss.emd_max_distance = 0.05;
    // Garment points where the template scan is more than garment_distance from the body (issue
    // #21): a skirt gets points of its own; a tight subject has no such surface (0.0 m^2 on both
    // tight test subjects) and trains exactly as without. BENCHMARKS "Garment points".
    o.garment_density = 1;
  } else if (name == "demo") {
    o.points = 4096;
    o.batch = 2;
    o.stage0_steps = 200;
    o.stage1_steps = 50;
    o.geometry_steps = 500;
    o.delta_net = Json{{"width", 128}, {"depth", 6}, {"output_init_scale", 0.01}};
    o.semantic_points = 8192;
    o.ae_steps = 300;
    o.appearance_steps = 150;
    o.appearance_points = 4096;
    o.checkpoint_every = 100;
    // Hands sampled 4x denser (avatar points and scan samples): hands CD 6.22 -> 1.96 mm on alice
    // and 4.79 -> 1.63 on the minimal subject, whole body better on both (BENCHMARKS "Hands:
    // part-aware point budget"). The cpu preset adds the rest of the bare-hand recipe.
    o.hand_density = 4;
    o.garment_density = 1;  // as in cpu
  } else if (name == "tiny") {
    // Seconds, for tests: small networks, few points, few steps.
    o.points = 512;
    o.batch = 2;
    o.stage0_steps = 300;  // fewer leave LBSNet on its initial plateau (loss 0.65 after 60 steps)
    o.stage1_steps = 10;
    o.geometry_steps = 80;
    o.lr_delta = 2e-3;
    o.lr_lbs = 1e-3;
    o.delta_net = Json{{"width", 64}, {"depth", 4}, {"output_init_scale", 0.01}};
    o.lbs_net = Json{{"width", 32}, {"depth", 3}};
    o.color = Json{{"width", 32}};
    o.semantic_points = 2048;  // 1,024 points mesh into a blobby body with detached hands
    o.semantic_steps = 30;
    o.attribute_samples = 20000;
    o.ae_steps = 100;
    o.ae_batch = 1024;
    o.appearance_steps = 40;
    o.appearance_points = 1024;
    o.lr_features = 1e-2;
    o.checkpoint_every = 25;
  } else {
    SPA_THROW("unknown training preset '{}' (valid presets: {})", name, fmt::join(preset_names(), ", "));
  }
  return o;
}

}  // namespace spa::train
