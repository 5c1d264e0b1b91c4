// JSON configs: nlohmann::json, with merge-patch inheritance (a preset, then a user file, then
// command-line overrides) and typed lookups that name the key on error.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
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

// dst = j[key] when j is an object holding key (a member of type Json is merge-patched instead,
// and must be given an object); a value of the wrong type names `what` and the key.
template <class T>
void read_json_field(const Json& j, const char* key, T& dst, const std::string& what) {
  if (!j.is_object() || !j.contains(key)) return;
  try {
    if constexpr (std::is_same_v<T, Json>) {
      SPA_CHECK(j.at(key).is_object(), "{}: '{}' must be an object", what, key);
      dst = merge_patch(dst, j.at(key));
    } else {
      dst = j.at(key).get<T>();
    }
  } catch (const nlohmann::json::exception& e) {
    SPA_THROW("{}: key '{}' has the wrong type ({}): {}", what, key, j.at(key).type_name(), e.what());
  }
}

}  // namespace spa

// One JSON mechanism for every options struct: a field list names the members once,
//   #define SPA_MLP_FIELDS(X) X(in_dim) X(out_dim) X(width) ...
// (the JSON key is the member's name) and these expand it, so that the valid keys, the reader
// and the writer cannot drift apart:
//   SPA_JSON_KEYS(FIELDS)                     std::vector<std::string> of the keys, in list order
//   SPA_JSON_WRITE(FIELDS, object, json)      json[key] = object.member for every field
//   SPA_JSON_READ(FIELDS, json, object, what) object.member = json[key] for the keys present
//                                             (read_json_field; `what` names the options in errors)
//   SPA_JSON_OPTIONS(T, FIELDS, what)         defines T::from_json(j), T::from_json(j, defaults)
//                                             (keys checked, then read over the defaults) and T::to_json()
#define SPA_JSON_KEY_(f) #f,
#define SPA_JSON_KEYS(FIELDS) (std::vector<std::string>{FIELDS(SPA_JSON_KEY_)})
#define SPA_JSON_WRITE_(f) spa_json_out_[#f] = spa_json_src_.f;
#define SPA_JSON_WRITE(FIELDS, object, json) \
  do {                                       \
    const auto& spa_json_src_ = (object);    \
    ::spa::Json& spa_json_out_ = (json);     \
    FIELDS(SPA_JSON_WRITE_)                  \
  } while (0)
#define SPA_JSON_READ_(f) ::spa::read_json_field(spa_json_in_, #f, spa_json_dst_.f, spa_json_what_);
#define SPA_JSON_READ(FIELDS, json, object, what) \
  do {                                            \
    const ::spa::Json& spa_json_in_ = (json);     \
    auto& spa_json_dst_ = (object);               \
    const std::string spa_json_what_ = (what);    \
    FIELDS(SPA_JSON_READ_)                        \
  } while (0)
#define SPA_JSON_OPTIONS(T, FIELDS, what)                                   \
  T T::from_json(const ::spa::Json& j) { return from_json(j, T{}); }        \
  T T::from_json(const ::spa::Json& j, const T& defaults) {                 \
    ::spa::check_json_keys(j, SPA_JSON_KEYS(FIELDS), what);                 \
    T o = defaults;                                                         \
    SPA_JSON_READ(FIELDS, j, o, what);                                      \
    return o;                                                               \
  }                                                                         \
  ::spa::Json T::to_json() const {                                          \
    ::spa::Json j = ::spa::Json::object();                                  \
    SPA_JSON_WRITE(FIELDS, *this, j);                                       \
    return j;                                                               \
  }
