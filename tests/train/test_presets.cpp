// Presets as data (train/presets.h): presets/*.json are real options, minimal, embedded as they
// are on disk, and resolve to exactly the options the C++ presets had (golden_presets/*.json,
// TrainOptions::to_json() of each preset captured before the presets moved to JSON).
#include <gtest/gtest.h>

#include <map>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/train/presets.h"

namespace spa::train {
namespace {

const fs::path kPresetDir = fs::path(SPA_SOURCE_DIR) / "presets";
const fs::path kGoldenDir = fs::path(SPA_SOURCE_DIR) / "tests" / "train" / "golden_presets";

Json without_file_keys(Json j) {
  j.erase("description");
  j.erase("inherits");
  return j;
}

TEST(Presets, BuiltInAreTheFourInOrder) {
  EXPECT_EQ(TrainOptions::preset_names(), (std::vector<std::string>{"tiny", "demo", "cpu", "paper"}));
}

TEST(Presets, EmbeddedTextIsTheFileOnDisk) {
  for (const auto& p : builtin_presets())
    EXPECT_EQ(p.text, read_file_text(kPresetDir / (p.name + ".json"))) << p.name << ": rebuild to re-embed";
}

TEST(Presets, EveryKeyIsAnOption) {
  for (const auto& name : TrainOptions::preset_names()) {
    SCOPED_TRACE(name);
    const Json file = read_json_file(kPresetDir / (name + ".json"));
    ASSERT_TRUE(file.is_object());
    // apply_json refuses unknown keys, top level and under "loss".
    TrainOptions o;
    EXPECT_NO_THROW(o.apply_json(without_file_keys(file), name));
    const std::string d = preset_description(file);
    EXPECT_FALSE(d.empty()) << "a one-line \"description\" for spa train --list-presets";
    EXPECT_EQ(d.find('\n'), std::string::npos);
  }
  TrainOptions o;
  EXPECT_THROW(o.apply_json(Json{{"pionts", 512}}, "test"), Error);
  EXPECT_THROW(o.apply_json(Json{{"loss", {{"emd_max_distanse", 0.05}}}}, "test"), Error);
}

// Each key changes the options: no key repeats a default (or its parent's value).
TEST(Presets, FilesAreMinimal) {
  for (const auto& name : TrainOptions::preset_names()) {
    const Json file = builtin_preset_json(name);
    const Json full = TrainOptions::preset_options(name).to_json();
    const auto resolve_without = [&](const std::string& key, const std::string& sub) {
      Json f = file;
      if (sub.empty()) f.erase(key);
      else f[key].erase(sub);
      return resolve_preset(name, [&](const std::string& n) { return n == name ? f : builtin_preset_json(n); })
          .to_json();
    };
    const Json options = without_file_keys(file);  // items() of a temporary would dangle
    for (const auto& [k, v] : options.items()) {
      if (v.is_object() && k != "loss") {  // a patch over nn options: each of its keys
        for (const auto& [s, sv] : v.items())
          EXPECT_NE(resolve_without(k, s), full) << name << ": '" << k << "." << s << "' repeats the default";
      } else if (k == "loss") {
        for (const auto& [s, sv] : v.items())
          EXPECT_NE(resolve_without(k, s), full) << name << ": 'loss." << s << "' repeats the default";
      } else {
        EXPECT_NE(resolve_without(k, ""), full) << name << ": '" << k << "' repeats the default";
      }
    }
  }
}

TEST(Presets, ResolveToTheGoldenOptions) {
  for (const auto& name : TrainOptions::preset_names()) {
    const Json golden = read_json_file(kGoldenDir / (name + ".json"));
    const Json got = TrainOptions::preset_options(name).to_json();
    EXPECT_EQ(got, golden) << name << ": differences (JSON patch from golden): " << Json::diff(golden, got).dump();
    // --print-config and train_config.json of that preset reload as a --config to the same options.
    EXPECT_EQ(TrainOptions::resolve("", golden, "golden").to_json(), golden) << name;
  }
}

TEST(Presets, InheritsPatchesTheParentFirst) {
  std::map<std::string, Json> files{
      {"base", Json{{"description", "base"}, {"points", 1000}, {"batch", 4}, {"emd", {{"eps_final", 0.1}}}}},
      {"child", Json{{"inherits", "base"}, {"points", 2000}, {"emd", {{"method", "auction"}}}}},
      {"grandchild", Json{{"inherits", "child"}, {"batch", 3}, {"emd", {{"eps_final", nullptr}}}}},
      {"loop_a", Json{{"inherits", "loop_b"}}},
      {"loop_b", Json{{"inherits", "loop_a"}}},
      {"bad_key", Json{{"inherits", "base"}, {"pionts", 1}}},
  };
  const auto lookup = [&](const std::string& n) {
    const auto it = files.find(n);
    SPA_CHECK(it != files.end(), "no preset '{}'", n);
    return it->second;
  };
  const auto child = resolve_preset("child", lookup);
  EXPECT_EQ(child.preset, "child");
  EXPECT_EQ(child.points, 2000);
  EXPECT_EQ(child.batch, 4);
  EXPECT_EQ(child.emd, (Json{{"method", "auction"}, {"eps_final", 0.1}}));
  const auto grandchild = resolve_preset("grandchild", lookup);
  EXPECT_EQ(grandchild.points, 2000);
  EXPECT_EQ(grandchild.batch, 3);
  EXPECT_EQ(grandchild.emd, (Json{{"method", "auction"}}));  // null removes a parent's key (merge patch)
  EXPECT_THROW(resolve_preset("loop_a", lookup), Error);
  EXPECT_THROW(resolve_preset("bad_key", lookup), Error);
  EXPECT_THROW(resolve_preset("missing", lookup), Error);
  EXPECT_THROW(builtin_preset_json("huge"), Error);
}

}  // namespace
}  // namespace spa::train
