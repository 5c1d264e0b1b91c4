#include "spa/avatar/avatar.h"

#include <chrono>
#include <cstdio>
#include <ctime>

#include "spa/nn/module_io.h"
#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"
#include "spa/core/hash.h"
#include "spa/core/log.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"

#ifndef SPA_GIT_COMMIT
#define SPA_GIT_COMMIT "unknown"
#endif

namespace spa::avatar {

// ---------------------------------------------------------------------------------------------
BodyFingerprint BodyFingerprint::of(const body::SmplxModel& model) {
  BodyFingerprint f;
  f.num_vertices = model.num_vertices();
  f.num_faces = model.num_faces();
  f.num_joints = model.num_joints();
  f.num_betas = model.num_betas();
  f.num_expression = model.num_expression();
  f.v_template_hash = model.v_template_hash();
  f.shape_hash = model.shape_hash();
  return f;
}

// The records' JSON keys (core/json.h SPA_JSON_*); absent keys keep the struct's defaults.
#define SPA_BODY_FINGERPRINT_FIELDS(X) \
  X(num_vertices) X(num_faces) X(num_joints) X(num_betas) X(num_expression) X(v_template_hash) X(shape_hash)
#define SPA_PROVENANCE_FIELDS(X) X(subject) X(git_commit) X(spa_version) X(created_utc) X(seed) X(train_seconds)

Json BodyFingerprint::to_json() const {
  Json j = Json::object();
  SPA_JSON_WRITE(SPA_BODY_FINGERPRINT_FIELDS, *this, j);
  return j;
}

BodyFingerprint BodyFingerprint::from_json(const Json& j, const std::string& what) {
  SPA_CHECK(j.is_object(), "{}: 'body' must be an object", what);
  BodyFingerprint f;
  SPA_JSON_READ(SPA_BODY_FINGERPRINT_FIELDS, j, f, what + " 'body'");
  return f;
}

void BodyFingerprint::check_matches(const BodyFingerprint& m, const std::string& what) const {
  SPA_CHECK(num_vertices == m.num_vertices && num_faces == m.num_faces && num_joints == m.num_joints,
            "{} was trained on a body model with V={} F={} J={}, but the given model has V={} F={} J={}: "
            "use the model file the avatar was trained with",
            what, num_vertices, num_faces, num_joints, m.num_vertices, m.num_faces, m.num_joints);
  SPA_CHECK(num_betas == m.num_betas && num_expression == m.num_expression,
            "{} expects {} shape and {} expression components, the given model has {} and {}", what,
            num_betas, num_expression, m.num_betas, m.num_expression);
  SPA_CHECK(v_template_hash == m.v_template_hash,
            "{} was trained on a body model with v_template hash {}, the given model's is {} (same "
            "layout, different model file): use the model file the avatar was trained with",
            what, v_template_hash, m.v_template_hash);
  SPA_CHECK(shape_hash.empty() || shape_hash == m.shape_hash,
            "{} was trained on a body model with shape-space hash {}, the given model's is {} (same template, "
            "different shapedirs or J_regressor): use the model file the avatar was trained with",
            what, shape_hash, m.shape_hash);
}

// ---------------------------------------------------------------------------------------------
Json Provenance::to_json() const {
  Json j = Json::object();
  SPA_JSON_WRITE(SPA_PROVENANCE_FIELDS, *this, j);
  return j;
}

Provenance Provenance::from_json(const Json& j) {
  Provenance p;
  SPA_JSON_READ(SPA_PROVENANCE_FIELDS, j, p, "avatar provenance");
  return p;
}

namespace {
// The revision of the source tree this binary was built from. Asked of git at runtime first (the
// configure-time value goes stale when only some files are rebuilt), with the build-time value
// as the fallback for installed binaries.
std::string git_commit_now() {
  const std::string cmd = fmt::format("git -C '{}' rev-parse HEAD 2>/dev/null", SPA_SOURCE_DIR);
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[128];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  if (out.size() == 40) {
    // Mark uncommitted changes, so an avatar built from a dirty tree says so.
    const std::string dirty_cmd =
        fmt::format("git -C '{}' status --porcelain --untracked-files=no 2>/dev/null", SPA_SOURCE_DIR);
    std::string dirty;
    if (FILE* p = popen(dirty_cmd.c_str(), "r")) {
      char buf[256];
      while (fgets(buf, sizeof buf, p)) dirty += buf;
      pclose(p);
    }
    return dirty.empty() ? out : out + "-dirty";
  }
  return SPA_GIT_COMMIT;
}
}  // namespace

Provenance Provenance::current() {
  Provenance p;
  p.git_commit = git_commit_now();
  p.spa_version = SPA_VERSION;
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  p.created_utc = buf;
  return p;
}

// ---------------------------------------------------------------------------------------------
namespace {

void check_shape(const torch::Tensor& t, const std::vector<int64_t>& shape, const std::string& what,
                 const std::string& key) {
  SPA_CHECK(t.defined(), "{}: '{}' is missing", what, key);
  SPA_CHECK(t.sizes().vec() == shape, "{}: '{}' has shape {}, expected {}", what, key, shape_str(t.sizes()),
            shape_str(shape));
}

}  // namespace

nn::TensorMap module_arrays(const io::NpzMap& arrays, const std::string& prefix) {
  nn::TensorMap out;
  for (const auto& [k, v] : arrays)
    if (k.compare(0, prefix.size(), prefix) == 0) out[k.substr(prefix.size())] = io::npy_to_tensor(v);
  return out;
}

void Avatar::validate(const std::string& what) const {
  SPA_CHECK(points.defined() && points.dim() == 2 && points.size(1) == 3 && points.size(0) > 0,
            "{}: 'points' must be [N,3] with N > 0, got {}", what,
            points.defined() ? shape_str(points.sizes()) : "undefined");
  const int64_t N = points.size(0);
  check_shape(normals, {N, 3}, what, "normals");
  check_shape(labels, {N}, what, "labels");
  SPA_CHECK(features.defined() && features.dim() == 2 && features.size(0) == N,
            "{}: 'features' must be [{},C], got {}", what, N,
            features.defined() ? shape_str(features.sizes()) : "undefined");
  check_shape(face_ids, {N}, what, "face_ids");
  check_shape(barycentrics, {N, 3}, what, "barycentrics");
  check_shape(A_template, {body.num_joints, 4, 4}, what, "A_template");
  check_shape(mean_betas, {body.num_betas}, what, "mean_betas");
  check_shape(template_expression, {body.num_expression}, what, "template_expression");
  check_shape(template_body_pose, {63}, what, "template_body_pose");
  SPA_CHECK(delta_net && lbs_net && color_decoder, "{}: networks are missing", what);
  SPA_CHECK(torch::isfinite(points).all().item<bool>(), "{}: 'points' has non-finite values", what);
  if (labels.numel()) {
    const auto lo = labels.min().item<int64_t>(), hi = labels.max().item<int64_t>();
    SPA_CHECK(lo >= 0 && hi < 8, "{}: 'labels' must be part ids 0..7, got range [{}, {}]", what, lo, hi);
  }
}

void Avatar::save(const fs::path& dir) const {
  validate("avatar to save to " + dir.string());
  fs::create_directories(dir);
  io::NpzMap arrays;
  auto put = [&](const std::string& key, const torch::Tensor& t) {
    arrays[key] = io::tensor_to_npy(t.detach().to(torch::kCPU).contiguous());
  };
  put("points", points.to(torch::kFloat32));
  put("normals", normals.to(torch::kFloat32));
  put("labels", labels.to(torch::kInt64));
  put("features", features.to(torch::kFloat32));
  put("face_ids", face_ids.to(torch::kInt64));
  put("barycentrics", barycentrics.to(torch::kFloat32));
  put("A_template", A_template.to(torch::kFloat32));
  put("mean_betas", mean_betas.to(torch::kFloat32));
  put("template_expression", template_expression.to(torch::kFloat32));
  put("template_body_pose", template_body_pose.to(torch::kFloat32));
  for (auto& [k, v] : nn::module_state(*delta_net)) put("delta_net/" + k, v);
  for (auto& [k, v] : nn::module_state(*lbs_net)) put("lbs_net/" + k, v);
  for (auto& [k, v] : nn::module_state(*color_decoder)) put("color_decoder/" + k, v);

  const fs::path npz = dir / "avatar.npz";
  io::write_npz(npz, arrays, true);
  const auto bytes = read_file_bytes(npz);

  Json j;
  j["format"] = kAvatarFormatName;
  j["version"] = kAvatarFormatVersion;
  j["num_points"] = num_points();
  j["feature_dim"] = features.size(1);
  j["body"] = body.to_json();
  j["networks"] = Json{{"delta_net", delta_net_options.to_json()},
                       {"lbs_net", lbs_net_options.to_json()},
                       {"lbs_parents", lbs_parents},
                       {"color", color_options.to_json()}};
  j["config"] = config;
  j["provenance"] = provenance.to_json();
  j["arrays"] = Json{{"file", "avatar.npz"}, {"bytes", bytes.size()}, {"fnv1a", fnv1a_hex(bytes.data(), bytes.size())}};
  write_json_file(dir / "avatar.json", j);
}

Avatar Avatar::load(const fs::path& dir) {
  const fs::path json_path = dir / "avatar.json";
  SPA_CHECK(fs::is_directory(dir), "'{}' is not an avatar folder (expected a folder with avatar.json and "
            "avatar.npz, as written by 'spa train')", dir.string());
  SPA_CHECK(fs::exists(json_path), "'{}' has no avatar.json: not an avatar folder, or training has not "
            "finished (resume it with 'spa train --resume')", dir.string());
  const Json j = read_json_file(json_path);
  const std::string what = json_path.string();
  const auto format = json_get<std::string>(j, "format", "");
  SPA_CHECK(format == kAvatarFormatName, "{}: 'format' is '{}', expected '{}'", what, format, kAvatarFormatName);
  const auto version = json_get<int>(j, "version", -1);
  SPA_CHECK(version == kAvatarFormatVersion,
            "{}: avatar format version {} is not supported by this spa ({}), which reads version {}; "
            "retrain the avatar or use the spa release that wrote it",
            what, version, SPA_VERSION, kAvatarFormatVersion);

  const Json& arr = j.at("arrays");
  const fs::path npz = dir / json_get<std::string>(arr, "file", "avatar.npz");
  const auto bytes = read_file_bytes(npz);
  const auto want_bytes = json_get<uint64_t>(arr, "bytes", 0);
  const auto want_hash = json_get<std::string>(arr, "fnv1a", "");
  SPA_CHECK(bytes.size() == want_bytes && fnv1a_hex(bytes.data(), bytes.size()) == want_hash,
            "{}: size or hash ({} bytes, {}) differs from what avatar.json records ({} bytes, {}): the "
            "folder was changed or only partly written",
            npz.string(), bytes.size(), fnv1a_hex(bytes.data(), bytes.size()), want_bytes, want_hash);
  const io::NpzMap arrays = io::read_npz(npz);
  auto get = [&](const std::string& key) {
    auto it = arrays.find(key);
    SPA_CHECK(it != arrays.end(), "{}: array '{}' is missing", npz.string(), key);
    return io::npy_to_tensor(it->second);
  };

  Avatar a;
  a.body = BodyFingerprint::from_json(j.at("body"), what);
  a.config = j.value("config", Json::object());
  a.provenance = Provenance::from_json(j.value("provenance", Json::object()));
  const Json& nets = j.at("networks");
  a.delta_net_options = nn::DeltaNetOptions::from_json(nets.at("delta_net"));
  a.lbs_net_options = nn::LbsNetOptions::from_json(nets.at("lbs_net"));
  a.color_options = nn::ColorAutoencoderOptions::from_json(nets.at("color"));
  a.lbs_parents = nets.at("lbs_parents").get<std::vector<int>>();
  SPA_CHECK(static_cast<int64_t>(a.lbs_parents.size()) == a.body.num_joints,
            "{}: networks.lbs_parents has {} joints, the body fingerprint {}", what, a.lbs_parents.size(),
            a.body.num_joints);

  a.points = get("points").to(torch::kFloat32);
  a.normals = get("normals").to(torch::kFloat32);
  a.labels = get("labels").to(torch::kInt64);
  a.features = get("features").to(torch::kFloat32);
  a.face_ids = get("face_ids").to(torch::kInt64);
  a.barycentrics = get("barycentrics").to(torch::kFloat32);
  a.A_template = get("A_template").to(torch::kFloat32);
  a.mean_betas = get("mean_betas").to(torch::kFloat32);
  a.template_expression = get("template_expression").to(torch::kFloat32);
  a.template_body_pose = get("template_body_pose").to(torch::kFloat32);

  a.delta_net = nn::DeltaNet(a.delta_net_options);
  a.lbs_net = nn::LbsNet(a.lbs_net_options, a.lbs_parents);
  a.color_decoder = nn::ColorDecoder(a.color_options);
  nn::load_module_state(*a.delta_net, module_arrays(arrays, "delta_net/"), npz.string() + " [delta_net]");
  nn::load_module_state(*a.lbs_net, module_arrays(arrays, "lbs_net/"), npz.string() + " [lbs_net]");
  nn::load_module_state(*a.color_decoder, module_arrays(arrays, "color_decoder/"), npz.string() + " [color_decoder]");
  a.delta_net->eval();
  a.lbs_net->eval();
  a.color_decoder->eval();
  a.validate(dir.string());
  return a;
}

void Avatar::to(torch::Device device) {
  for (auto* t : {&points, &normals, &labels, &features, &face_ids, &barycentrics, &A_template, &mean_betas,
                  &template_expression, &template_body_pose})
    if (t->defined()) *t = t->to(device);
  if (delta_net) delta_net->to(device);
  if (lbs_net) lbs_net->to(device);
  if (color_decoder) color_decoder->to(device);
}

}  // namespace spa::avatar
