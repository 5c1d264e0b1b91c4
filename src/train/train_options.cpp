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

// preset_names() and preset_options(): src/train/presets.cpp (the presets are presets/*.json).

}  // namespace spa::train
