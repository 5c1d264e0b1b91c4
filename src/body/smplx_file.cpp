#include "spa/body/smplx_file.h"

#include <cctype>

#include "spa/core/error.h"
#include "spa/io/pickle.h"

namespace spa::body {

io::NpzMap read_smplx_file(const fs::path& path) {
  const std::string source = path.string();
  SPA_CHECK(fs::exists(path), "SMPL-X model file '{}' does not exist", source);
  std::string ext = path.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  if (ext == ".npz") {
    std::vector<std::string> skipped;  // joint2num, part2num... (pickled dicts) are not needed
    return io::read_npz(path, &skipped);
  }
  if (ext == ".pkl" || ext == ".pickle") {
    const io::PyValue root = io::read_pickle(path);
    SPA_CHECK(root.kind() == io::PyValue::Kind::Dict, "{}: expected a pickled dict of model arrays", source);
    io::NpzMap arrays;
    for (const auto& key : root.keys()) {
      const io::PyValue* value = root.get(key);
      if (value && value->kind() == io::PyValue::Kind::Array && !value->as_array().is_object())
        arrays[key] = value->as_array();
    }
    return arrays;
  }
  SPA_THROW("{}: unknown SMPL-X model file type '{}'; expected .npz or .pkl", source, ext);
}

}  // namespace spa::body
