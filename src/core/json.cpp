#include "spa/core/json.h"

namespace spa {

Json merge_patch(Json base, const Json& patch) {
  base.merge_patch(patch);
  return base;
}

Json read_json_file(const fs::path& path) {
  const std::string text = read_file_text(path);
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    SPA_THROW("'{}' is not valid JSON: {}", path.string(), e.what());
  }
}

void write_json_file(const fs::path& path, const Json& value) { write_text_atomic(path, value.dump(2) + "\n"); }

}  // namespace spa
