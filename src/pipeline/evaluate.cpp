#include "spa/pipeline/evaluate.h"

#include <array>
#include <chrono>
#include <cmath>

#include "spa/body/params_io.h"
#include "spa/body/pose_distance.h"
#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/core/stopwatch.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/io/mesh_io.h"
#include "spa/mesh/mesh_checks.h"

namespace spa::pipeline {
namespace {


std::vector<bool> membership(int64_t V, const std::vector<int>& ids) {
  std::vector<bool> m(V, false);
  for (int v : ids) m[v] = true;
  return m;
}

const char* kMethods[] = {"avatar", "smplx", "scan-points"};

// The body poses of the subject's train split [T,63] (undefined when it has none).
torch::Tensor training_poses(const data::XHumansSubject& subject, const body::SmplxModel& model) {
  if (subject.train.empty()) return {};
  std::vector<torch::Tensor> poses;
  for (const auto& ref : subject.train) poses.push_back(body::load_params(ref.params, model).body_pose.cpu());
  return torch::cat(poses);
}

}  // namespace

EvalReport evaluate_avatar(const CompositeAvatar& avatar, const body::SmplxModel& model,
                           const data::XHumansSubject& subject, const EvalOptions& options) {
  SPA_CHECK(options.split == "train" || options.split == "test", "eval: unknown split '{}'; valid: train, test",
            options.split);
  const auto& refs_all = options.split == "test" ? subject.test : subject.train;
  SPA_CHECK(!refs_all.empty(), "eval: subject '{}' has no {} frames", subject.root.string(), options.split);
  const int64_t n = static_cast<int64_t>(refs_all.size());
  const int64_t last = options.range.last < 0 ? n : std::min(options.range.last, n);
  SPA_CHECK(options.range.first < last, "eval: frame range selects nothing ({} frames in the split)", n);
  SPA_CHECK(options.shards >= 1 && options.shard >= 0 && options.shard < options.shards,
            "eval: shard {} of {} is out of range", options.shard, options.shards);
  const int64_t selected = last - options.range.first;
  const int64_t begin = options.range.first + selected * options.shard / options.shards,
                end = options.range.first + selected * (options.shard + 1) / options.shards;

  EvalReport report;
  report.train_seconds = avatar.components.front().geometry->provenance.train_seconds;
  const auto hands = membership(model.num_vertices(), model.hand_vertex_ids());
  const auto face = membership(model.num_vertices(), model.face_vertex_ids());
  AnimateOptions ao;
  ao.mesher = options.mesher;
  ao.drop_strays = options.drop_strays;
  const torch::Tensor train_poses = training_poses(subject, model);
  Progress progress("eval", end - begin);
  for (int64_t i = begin; i < end; ++i) {
    const auto& ref = refs_all[i];
    const std::string name = ref.take + "/" + ref.frame_id;
    const data::ScanFrame frame = data::load_frame(ref, model);
    Mesh gt = frame.scan;
    gt.normals.resize(0, 3);

    torch::NoGradGuard no_grad;
    auto t = Clock::now();
    const Mesh pred = animate_frame(avatar, model, frame.params, ao);
    const double avatar_s = since(t);
    t = Clock::now();
    const auto body_out = model.forward(frame.params);
    Mesh body_mesh;
    body_mesh.vertices = to_matx3f(body_out.vertices[0]);
    body_mesh.faces = to_matx3i(model.faces());
    const double body_s = since(t);
    const double pose_deg =
        train_poses.defined()
            ? body::nearest_pose_distance(frame.params.body_pose.cpu(), train_poses).item<double>() * 180.0 / M_PI
            : -1.0;

    std::vector<std::pair<std::string, std::pair<Mesh, double>>> methods;
    methods.push_back({"avatar", {pred, avatar_s}});
    if (options.baselines) {
      methods.push_back({"smplx", {body_mesh, body_s}});
      t = Clock::now();
      const int64_t np = options.scan_points > 0 ? options.scan_points : avatar.num_points();
      const auto samples = geometry::sample_surface(frame.scan, np, options.metrics.seed + 7);
      Mesh scan_mesh = mesh::reconstruct_surface(samples.points, samples.normals, options.mesher);
      methods.push_back({"scan-points", {std::move(scan_mesh), since(t)}});
    }
    if (!options.mesh_dir.empty())
      for (const auto& [method, mesh_time] : methods)
        if (method != "smplx")
          io::write_mesh(options.mesh_dir / fmt::format("{}_{}.{}.ply", ref.take, ref.frame_id, method), mesh_time.first);
    const eval::SampleMask hand_mask = eval::nearest_vertex_mask(body_mesh.vertices, hands);
    const eval::SampleMask face_mask = eval::nearest_vertex_mask(body_mesh.vertices, face);
    for (const auto& [method, mesh_time] : methods) {
      const Mesh& m = mesh_time.first;
      const std::array<int64_t, 3> pieces{mesh::detached_pieces(m), mesh::detached_pieces(m, hand_mask),
                                          mesh::detached_pieces(m, face_mask)};
      report.rows.push_back({name, method, "all", eval::compare_meshes(mesh_time.first, gt, options.metrics),
                             mesh_time.second, pieces[0]});
      report.rows.push_back({name, method, "hands", eval::compare_meshes(mesh_time.first, gt, options.metrics, &hand_mask),
                             mesh_time.second, pieces[1]});
      report.rows.push_back({name, method, "face", eval::compare_meshes(mesh_time.first, gt, options.metrics, &face_mask),
                             mesh_time.second, pieces[2]});
    }
    for (size_t k = report.rows.size() - 3 * methods.size(); k < report.rows.size(); ++k)
      report.rows[k].train_pose_deg = pose_deg;
    const auto& all = report.rows[report.rows.size() - 3 * methods.size()].metrics;
    progress.tick(1, fmt::format("{} CD {:.2f} mm NC {:.3f} (nearest training pose {:.1f} deg)", name, all.cd_mm, all.nc,
                                 pose_deg));
  }
  progress.finish();
  report.markdown = mean_table_markdown(report.rows, report.train_seconds);
  return report;
}

std::string mean_table_markdown(const std::vector<EvalRow>& rows, double train_seconds) {
  std::string md =
      "| method | CD all (mm) | CD-MAX all (mm) | NC all | IoU all | bbox-IoU all | CD hands (mm) | CD-MAX hands (mm) | "
      "NC hands | IoU hands | CD face (mm) | NC face | detached pieces all / hands (per frame) | inference (s/frame) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const char* method : kMethods) {
    std::map<std::string, std::vector<const EvalRow*>> by_region;
    for (const auto& r : rows)
      if (r.method == method) by_region[r.region].push_back(&r);
    if (by_region["all"].empty()) continue;
    auto mean_of = [&](const char* region, auto value) {
      const auto& v = by_region[region];
      double s = 0;
      for (const auto* r : v) s += static_cast<double>(value(*r));
      return v.empty() ? 0.0 : s / v.size();
    };
    auto mean = [&](const char* region, double eval::SurfaceMetrics::*field) {
      return mean_of(region, [field](const EvalRow& r) { return r.metrics.*field; });
    };
    auto mean_pieces = [&](const char* region) { return mean_of(region, [](const EvalRow& r) { return r.detached; }); };
    double secs = 0;
    for (const auto* r : by_region["all"]) secs += r->seconds;
    secs /= by_region["all"].size();
    md += fmt::format("| {} | {:.2f} | {:.2f} | {:.4f} | {:.4f} | {:.4f} | {:.2f} | {:.2f} | {:.4f} | {:.4f} | {:.2f} | {:.4f} | {:.2f} / {:.2f} | {:.3f} |\n",
                      method, mean("all", &eval::SurfaceMetrics::cd_mm), mean("all", &eval::SurfaceMetrics::cd_max_mm),
                      mean("all", &eval::SurfaceMetrics::nc), mean("all", &eval::SurfaceMetrics::iou),
                      mean("all", &eval::SurfaceMetrics::bbox_iou), mean("hands", &eval::SurfaceMetrics::cd_mm),
                      mean("hands", &eval::SurfaceMetrics::cd_max_mm), mean("hands", &eval::SurfaceMetrics::nc),
                      mean("hands", &eval::SurfaceMetrics::iou), mean("face", &eval::SurfaceMetrics::cd_mm),
                      mean("face", &eval::SurfaceMetrics::nc), mean_pieces("all"), mean_pieces("hands"), secs);
  }
  md += fmt::format("\nFrames: {}. Training time of the avatar: {}. IoU is volumetric (dense grid); bbox-IoU is the "
                    "axis-aligned bounding-box IoU that the authors' code reports as \"IoU\". avatar = ours; smplx = the "
                    "posed body model alone (lower bar); scan-points = points sampled on the scan, meshed by the same "
                    "mesher (the mesher's own error).\n",
                    [&] {
                      int64_t n = 0;
                      for (const auto& r : rows) n += r.method == std::string("avatar") && r.region == std::string("all");
                      return n;
                    }(),
                    train_seconds > 0 ? format_duration(train_seconds) : std::string("unknown"));
  double sum = 0, worst = 0;
  int64_t known = 0;
  for (const auto& r : rows)
    if (r.method == std::string("avatar") && r.region == std::string("all") && r.train_pose_deg >= 0) {
      sum += r.train_pose_deg;
      worst = std::max(worst, r.train_pose_deg);
      ++known;
    }
  if (known > 0)
    md += fmt::format("Pose novelty: the nearest pose of the subject's train split is {:.1f} deg away on average (mean "
                      "body-joint rotation), {:.1f} deg at most; per frame in per_frame.csv (train_pose_deg). Far test "
                      "poses are ones the avatar extrapolates to.\n",
                      sum / known, worst);
  return md;
}

Json eval_report_json(const EvalReport& report) {
  Json rows = Json::array();
  for (const auto& r : report.rows) {
    const auto& m = r.metrics;
    rows.push_back({{"frame", r.frame}, {"method", r.method}, {"region", r.region}, {"cd_mm", m.cd_mm},
                    {"cd_max_mm", m.cd_max_mm}, {"nc", m.nc}, {"iou", m.iou}, {"bbox_iou", m.bbox_iou},
                    {"seconds", r.seconds}, {"iou_cells", m.iou_cells}, {"detached", r.detached},
                    {"train_pose_deg", r.train_pose_deg}});
  }
  return Json{{"rows", rows}, {"train_seconds", report.train_seconds}};
}

std::vector<EvalRow> eval_rows_from_json(const Json& rows, const std::string& what) {
  SPA_CHECK(rows.is_array(), "{}: 'rows' must be an array", what);
  std::vector<EvalRow> out;
  for (const auto& j : rows) {
    auto get = [&](const char* key) -> const Json& {
      SPA_CHECK(j.is_object() && j.contains(key), "{}: row {} has no '{}'", what, out.size(), key);
      return j.at(key);
    };
    EvalRow r;
    r.frame = get("frame").get<std::string>();
    r.method = get("method").get<std::string>();
    r.region = get("region").get<std::string>();
    r.metrics.cd_mm = get("cd_mm").get<double>();
    r.metrics.cd_max_mm = get("cd_max_mm").get<double>();
    r.metrics.nc = get("nc").get<double>();
    r.metrics.iou = get("iou").get<double>();
    r.metrics.bbox_iou = get("bbox_iou").get<double>();
    r.metrics.iou_cells = get("iou_cells").get<int64_t>();
    r.seconds = get("seconds").get<double>();
    r.detached = get("detached").get<int64_t>();
    // metrics.json files written before this field existed lack it.
    r.train_pose_deg = j.contains("train_pose_deg") ? j.at("train_pose_deg").get<double>() : -1.0;
    out.push_back(std::move(r));
  }
  return out;
}

void write_eval_report(const EvalReport& report, const fs::path& out) {
  ensure_writable_dir(out);
  std::string csv = "frame,method,region,cd_mm,cd_max_mm,nc,iou,bbox_iou,seconds,detached,train_pose_deg\n";
  for (const auto& r : report.rows) {
    const auto& m = r.metrics;
    csv += fmt::format("{},{},{},{:.4f},{:.4f},{:.5f},{:.5f},{:.5f},{:.4f},{},{:.2f}\n", r.frame, r.method, r.region,
                       m.cd_mm, m.cd_max_mm, m.nc, m.iou, m.bbox_iou, r.seconds, r.detached, r.train_pose_deg);
  }
  write_text_atomic(out / "per_frame.csv", csv);
  write_json_file(out / "metrics.json", eval_report_json(report));
  write_text_atomic(out / "metrics.md", report.markdown);
}

}  // namespace spa::pipeline
