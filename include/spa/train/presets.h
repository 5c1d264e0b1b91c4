// Training presets as data: presets/NAME.json (tiny | demo | cpu | paper), each a JSON merge patch
// over TrainOptions' defaults, applied by TrainOptions::apply_json as a --config file is. The files
// are embedded in the library at build time (src/train/embed_presets.cmake), so a bare build
// folder has them, and installed to share/spa/presets. Besides option keys a preset file may hold
//   "description": one line, shown by `spa train --list-presets`;
//   "inherits": the name of a parent preset, applied first (instant-ngp's config inheritance).
// Why each preset sets what it sets: presets/README.md.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "spa/core/json.h"
#include "spa/train/train_options.h"

namespace spa::train {

struct PresetFile {
  std::string name;  // tiny, demo, ...
  std::string text;  // the JSON text of presets/NAME.json as embedded
};

// The built-in presets in their listing order (tiny, demo, cpu, paper).
const std::vector<PresetFile>& builtin_presets();

// presets/NAME.json parsed; unknown names are an error listing the valid ones.
Json builtin_preset_json(const std::string& name);

// The "description" line of a preset file ("" when it has none).
std::string preset_description(const Json& preset_file);

// Preset NAME's options: TrainOptions' defaults, then the patch of each preset up its "inherits"
// chain from the root down, then NAME's own (description and inherits dropped); preset = NAME.
// lookup(name) returns a preset file's JSON. A cycle of inherits, a non-object file and a key
// that is no option are errors naming the preset.
TrainOptions resolve_preset(const std::string& name, const std::function<Json(const std::string&)>& lookup);

}  // namespace spa::train
