#include "spa/train/presets.h"

#include <fmt/ranges.h>

#include <algorithm>

#include "spa/core/error.h"

namespace spa::train {

namespace {

struct EmbeddedPreset {
  const char* name;
  const char* text;
};

// {"tiny", R"(...)"}, ...: generated from presets/*.json (src/train/CMakeLists.txt).
const EmbeddedPreset kEmbedded[] = {
#include "spa_presets.inc"
};

// Keys of a preset file that are about the file, not options.
const char* const kFileKeys[] = {"description", "inherits"};

}  // namespace

const std::vector<PresetFile>& builtin_presets() {
  static const std::vector<PresetFile> presets = [] {
    std::vector<PresetFile> v;
    for (const auto& e : kEmbedded) v.push_back({e.name, e.text});
    return v;
  }();
  return presets;
}

std::vector<std::string> TrainOptions::preset_names() {
  std::vector<std::string> names;
  for (const auto& p : builtin_presets()) names.push_back(p.name);
  return names;
}

Json builtin_preset_json(const std::string& name) {
  for (const auto& p : builtin_presets()) {
    if (p.name != name) continue;
    try {
      return Json::parse(p.text);
    } catch (const Json::exception& e) {
      SPA_THROW("preset '{}' (presets/{}.json, embedded at build time): {}", name, name, e.what());
    }
  }
  SPA_THROW("unknown training preset '{}' (valid presets: {})", name, fmt::join(TrainOptions::preset_names(), ", "));
}

std::string preset_description(const Json& preset_file) {
  return json_get<std::string>(preset_file, "description", "");
}

TrainOptions resolve_preset(const std::string& name, const std::function<Json(const std::string&)>& lookup) {
  // The chain leaf -> root, then applied root first: a child's keys win over its parent's.
  std::vector<std::string> names{name};
  std::vector<Json> files;
  for (;;) {
    const std::string& n = names.back();
    Json f = lookup(n);
    SPA_CHECK(f.is_object(), "preset '{}' holds a JSON {}, expected an object (a merge patch of options)", n,
              f.type_name());
    const std::string parent = json_get<std::string>(f, "inherits", "");
    files.push_back(std::move(f));
    if (parent.empty()) break;
    SPA_CHECK(std::find(names.begin(), names.end(), parent) == names.end(),
              "preset '{}' inherits '{}', a cycle (chain: {} -> {})", n, parent, fmt::join(names, " -> "), parent);
    names.push_back(parent);
  }
  TrainOptions o;
  for (size_t i = files.size(); i-- > 0;) {
    Json patch = files[i];
    for (const char* k : kFileKeys) patch.erase(k);
    o.apply_json(patch, fmt::format("preset '{}'", names[i]));
  }
  o.preset = name;
  return o;
}

TrainOptions TrainOptions::preset_options(const std::string& name) { return resolve_preset(name, builtin_preset_json); }

}  // namespace spa::train
