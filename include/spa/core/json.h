// JSON configs: nlohmann::json, with merge-patch inheritance (a preset, then a user file, then
// command-line overrides) and typed lookups that name the key on error.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "spa/core/error.h"
#include "spa/core/fs.h"

namespace spa {

using Json = nlohmann::json;

// RFC 7386 merge patch: returns base with patch applied (null in patch deletes a key).
Json merge_patch(Json base, const Json& patch);

// Parses a JSON file; errors name the file and the parse position.
Json read_json_file(const fs::path& path);
void write_json_file(const fs::path& path, const Json& value);  // atomic, pretty-printed

// Rejects keys of `j` that are not in `allowed`, naming the bad key and the valid ones (`what`
// says whose options they are). A null `j` passes (nothing set).
void check_json_keys(const Json& j, const std::vector<std::string>& allowed, const std::string& what);

// j[key] as T, or fallback when absent; a present value of the wrong type names the key.
template <class T>
T json_get(const Json& j, const std::string& key, const T& fallback) {
  if (!j.is_object() || !j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const std::exception& e) {
    SPA_THROW("config key '{}' has the wrong type ({}): {}", key, j.at(key).type_name(), e.what());
  }
}

}  // namespace spa
