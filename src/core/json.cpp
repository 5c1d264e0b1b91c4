#include "spa/core/json.h"

#include <algorithm>

namespace spa {

void check_json_keys(const Json& j, const std::vector<std::string>& allowed, const std::string& what) {
  if (j.is_null()) return;
  SPA_CHECK(j.is_object(), "{}: expected a JSON object, got {}", what, j.type_name());
  for (const auto& item : j.items()) {
    if (std::find(allowed.begin(), allowed.end(), item.key()) == allowed.end()) {
      std::string valid;
      for (const auto& a : allowed) valid += (valid.empty() ? "" : ", ") + a;
      SPA_THROW("{}: unknown key '{}' (valid: {})", what, item.key(), valid);
    }
  }
}

Json merge_patch(Json base, const Json& patch) {
  base.merge_patch(patch);
  return base;
}

// Deeper documents are refused while parsing (the parser itself keeps its own stack): merge_patch,
// dump and comparison recurse once per level, and a file nested 100000 deep overflowed the stack.
constexpr int kMaxJsonDepth = 512;

Json read_json_file(const fs::path& path) {
  const std::string text = read_file_text(path);
  try {
    return Json::parse(text, [&](int depth, Json::parse_event_t, Json&) {
      SPA_CHECK(depth <= kMaxJsonDepth, "'{}' nests deeper than {} levels", path.string(), kMaxJsonDepth);
      return true;
    });
  } catch (const Json::parse_error& e) {
    SPA_THROW("'{}' is not valid JSON: {}", path.string(), e.what());
  }
}

void write_json_file(const fs::path& path, const Json& value) { write_text_atomic(path, value.dump(2) + "\n"); }

}  // namespace spa
