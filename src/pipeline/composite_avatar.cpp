#include "spa/pipeline/composite_avatar.h"

#include <unistd.h>

#include "spa/avatar/pose_avatar.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/core/torch_eigen.h"

namespace spa::pipeline {
namespace {

torch::Tensor all_indices(const avatar::Avatar& a) { return torch::arange(a.num_points(), torch::kInt64); }

// Point indices of `a` whose part label is in `parts` (or not in it, when `inside` is false).
torch::Tensor part_indices(const avatar::Avatar& a, const std::vector<int>& parts, bool inside) {
  auto labels = a.labels.to(torch::kCPU, torch::kInt64);
  auto mask = torch::zeros_like(labels, torch::kBool);
  for (int p : parts) mask |= labels == p;
  if (!inside) mask = ~mask;
  return torch::nonzero(mask).flatten();
}

void copy_avatar(const fs::path& from, const fs::path& to) {
  fs::create_directories(to);
  for (const char* f : {"avatar.json", "avatar.npz"}) {
    SPA_CHECK(fs::exists(from / f), "'{}' is not an avatar folder: {} is missing", from.string(), f);
    fs::copy_file(from / f, to / f, fs::copy_options::overwrite_existing);
  }
}

}  // namespace

body::SmplxModel CompositeAvatar::load_body_model(const fs::path& model_path) const {
  const fs::path path = model_path.empty() ? this->model_path() : model_path;
  SPA_CHECK(!path.empty(), "{}: the avatar does not record its body model; pass --model", root.string());
  auto model = body::SmplxModel::load(path);
  const auto fingerprint = avatar::BodyFingerprint::of(model);
  for (const auto& c : components) c.geometry->body.check_matches(fingerprint, root.string());
  return model;
}

fs::path CompositeAvatar::model_path() const {
  SPA_CHECK(!components.empty(), "avatar '{}' has no components", root.string());
  return json_get<std::string>(components.front().geometry->config, "model", "");
}

int64_t CompositeAvatar::num_points() const {
  int64_t n = 0;
  for (const auto& c : components) n += c.indices.numel();
  return n;
}

ComposeMode parse_compose_mode(const std::string& text) {
  if (text == "texture") return ComposeMode::Texture;
  if (text == "points") return ComposeMode::Points;
  SPA_THROW("unknown composition mode '{}'; valid: texture, points", text);
}

CompositeAvatar load_avatar_any(const fs::path& dir) {
  CompositeAvatar out;
  out.root = dir;
  std::error_code ec;
  if (fs::exists(dir / "composition.json", ec)) {
    out.description = read_json_file(dir / "composition.json");
    const auto format = json_get<std::string>(out.description, "format", "");
    const int version = json_get<int>(out.description, "version", -1);
    SPA_CHECK(format == kComposedFormatName, "'{}': format is '{}', expected '{}'",
              (dir / "composition.json").string(), format, kComposedFormatName);
    SPA_CHECK(version == kComposedFormatVersion, "'{}': version {} is not supported (this spa reads version {})",
              (dir / "composition.json").string(), version, kComposedFormatVersion);
    auto base = std::make_shared<const avatar::Avatar>(avatar::Avatar::load(dir / "sources/base"));
    auto donor = std::make_shared<const avatar::Avatar>(avatar::Avatar::load(dir / "sources/donor"));
    const auto parts = out.description.at("parts").get<std::vector<int>>();
    const auto mode = parse_compose_mode(out.description.at("mode").get<std::string>());
    out.components.push_back({base, base, part_indices(*base, parts, false)});
    if (mode == ComposeMode::Points) out.components.push_back({donor, donor, part_indices(*donor, parts, true)});
    else out.components.push_back({base, donor, part_indices(*base, parts, true)});
    return out;
  }
  SPA_CHECK(fs::exists(dir / "avatar.json", ec), "'{}' is not an avatar: neither avatar.json nor composition.json found",
            dir.string());
  auto a = std::make_shared<const avatar::Avatar>(avatar::Avatar::load(dir));
  out.components.push_back({a, a, all_indices(*a)});
  return out;
}

void compose_avatars(const fs::path& base_dir, const fs::path& donor_dir, const std::vector<int>& parts,
                     ComposeMode mode, const fs::path& out, bool force) {
  const bool replace = require_new_or_empty_output_dir(out, force, "spa compose", composed_avatar_files());
  SPA_CHECK(!parts.empty(), "compose: no parts given; valid parts: {}", [] {
    std::string s;
    for (int p = 0; p < body::kNumParts; ++p) s += (p ? ", " : "") + std::string(body::part_name(p));
    return s;
  }());
  const auto base = avatar::Avatar::load(base_dir);
  const auto donor = avatar::Avatar::load(donor_dir);
  // Both must pose with one body model: the composed avatar is driven by one set of SMPL-X params.
  base.body.check_matches(donor.body, donor_dir.string());
  if (mode == ComposeMode::Texture) {
    SPA_CHECK(base.num_points() == donor.num_points(),
              "compose --mode texture: '{}' has {} points and '{}' has {}; texture swaps need the same point layout",
              base_dir.string(), base.num_points(), donor_dir.string(), donor.num_points());
    SPA_CHECK(torch::equal(base.face_ids.cpu(), donor.face_ids.cpu()),
              "compose --mode texture: '{}' and '{}' were sampled on different body-model faces (different "
              "semantic sample layouts); use --mode points",
              base_dir.string(), donor_dir.string());
    SPA_CHECK(base.features.size(1) == donor.features.size(1), "compose: feature sizes differ ({} vs {})",
              base.features.size(1), donor.features.size(1));
  }
  for (int p : parts)
    SPA_CHECK(p >= 0 && p < body::kNumParts, "compose: part id {} is out of range 0..{}", p, body::kNumParts - 1);
  // Write next to the target and rename, so a failed compose leaves no half-made avatar. The
  // temporary folder is new (create_directory fails on an existing one), so only what this run
  // wrote is ever removed.
  const fs::path target = out.filename().empty() ? out.parent_path() : out;  // "out/"
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const fs::path tmp = target.parent_path() / fmt::format(".{}.composing{}", target.filename().string(), ::getpid());
  SPA_CHECK(fs::create_directory(tmp), "compose: the temporary folder '{}' already exists; remove it or retry",
            tmp.string());
  struct RemoveUnlessKept {
    fs::path path;
    ~RemoveUnlessKept() {
      std::error_code ec;
      if (!path.empty()) fs::remove_all(path, ec);
    }
  } cleanup{tmp};
  copy_avatar(base_dir, tmp / "sources/base");
  copy_avatar(donor_dir, tmp / "sources/donor");
  Json j;
  j["format"] = kComposedFormatName;
  j["version"] = kComposedFormatVersion;
  j["mode"] = mode == ComposeMode::Texture ? "texture" : "points";
  j["parts"] = parts;
  std::vector<std::string> names;
  for (int p : parts) names.push_back(body::part_name(p));
  j["part_names"] = names;
  j["base"] = fs::absolute(base_dir).string();
  j["donor"] = fs::absolute(donor_dir).string();
  write_json_file(tmp / "composition.json", j);
  // rename replaces an empty folder; an earlier composed avatar only with --force.
  if (replace) remove_output_dir(target, "spa compose", composed_avatar_files());
  fs::rename(tmp, target);
  cleanup.path.clear();
}

PosedComposite pose_composite(const CompositeAvatar& avatar, const body::SmplxModel& model,
                              const body::SmplxParams& params) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> pts, nrm, col, lab, gar;
  for (const auto& c : avatar.components) {
    if (c.indices.numel() == 0) continue;
    avatar::PoseOptions po;
    po.decode_colors = c.appearance == c.geometry;
    const auto posed = avatar::pose_avatar(*c.geometry, model, params, po);
    const auto idx = c.indices.to(posed.points.device());
    pts.push_back(posed.points[0].index_select(0, idx));
    nrm.push_back(posed.normals[0].index_select(0, idx));
    lab.push_back(posed.labels.index_select(0, idx));
    gar.push_back(c.geometry->face_ids.index_select(0, c.indices.to(c.geometry->face_ids.device())).lt(0).cpu());
    if (po.decode_colors) {
      col.push_back(posed.colors.index_select(0, idx));
    } else {
      const auto feats = c.appearance->features.index_select(0, c.indices.to(c.appearance->features.device()));
      col.push_back(avatar::decode_colors(*c.appearance, feats).to(posed.points.device()));
    }
  }
  SPA_CHECK(!pts.empty(), "avatar '{}' has no points to pose", avatar.root.string());
  PosedComposite out;
  out.points = to_matx3f(torch::cat(pts));
  out.normals = to_matx3f(torch::nn::functional::normalize(torch::cat(nrm), torch::nn::functional::NormalizeFuncOptions().dim(1)));
  out.colors = to_matx3f(torch::cat(col).clamp(0, 1));
  const auto l = torch::cat(lab).to(torch::kCPU, torch::kInt32).contiguous();
  out.labels = Eigen::Map<const VecXi>(l.data_ptr<int32_t>(), l.numel());
  const auto g = torch::cat(gar).to(torch::kUInt8).contiguous();
  out.garment.assign(g.data_ptr<uint8_t>(), g.data_ptr<uint8_t>() + g.numel());
  return out;
}

}  // namespace spa::pipeline
