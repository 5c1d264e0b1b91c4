#include "spa/pipeline/animate.h"

#include <algorithm>
#include <chrono>
#include <future>

#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/core/stopwatch.h"
#include "spa/geometry/knn.h"
#include "spa/io/image_io.h"
#include "spa/io/mesh_io.h"
#include "spa/io/ply.h"
#include "spa/mesh/stray_pieces.h"
#include "spa/pipeline/fixed_topology.h"
#include "spa/render/renderer.h"

namespace spa::pipeline {
namespace {


std::string file_stem(const std::string& frame_name) {
  std::string s = frame_name;
  for (char& c : s)
    if (c == '/' || c == '\\') c = '_';
  return s;
}

// The contact sheet (from `thumbs`, else the frames' PNGs), animate.json, then DONE.
void write_animation_end(const std::vector<MotionFrame>& frames, const fs::path& out, const AnimateOptions& options,
                         const AnimateReport& report, const std::vector<Image>* thumbs) {
  std::vector<Image> read;
  if (options.render && !thumbs) {  // every shard wrote its frames' PNGs
    for (const auto& frame : frames) read.push_back(io::read_image(out / (file_stem(frame.name) + ".png")));
    thumbs = &read;
  }
  if (options.render && !thumbs->empty())
    io::write_png(out / "contact_sheet.png",
                  render::contact_sheet(*thumbs, std::min<int>(6, static_cast<int>(thumbs->size()))));
  Json j;
  j["frames"] = report.frames;
  j["seconds"] = report.seconds;
  j["frames_per_second"] = report.frames / std::max(report.seconds, 1e-9);
  j["stage_seconds"] = report.stage_seconds;
  j["mesher"] = options.fixed ? std::string("fixed") : options.mesher.name;
  j["avatar"] = report.avatar.string();
  j["shards"] = options.shards;
  write_json_file(out / "animate.json", j);
  write_text_atomic(out / "DONE", "");
}

}  // namespace

MatX3u8 aggregate_vertex_colors(const MatX3f& vertices, const MatX3f& points, const MatX3f& point_colors, int k) {
  SPA_CHECK(points.rows() == point_colors.rows() && points.rows() > 0,
            "colour aggregation: {} points but {} colours", points.rows(), point_colors.rows());
  const geometry::KdTree tree(points);
  k = std::max(1, std::min<int>(k, static_cast<int>(points.rows())));
  MatX3u8 out(vertices.rows(), 3);
  at::parallel_for(0, vertices.rows(), 256, [&](int64_t begin, int64_t end) {
    std::vector<int64_t> idx(k);
    std::vector<float> d2(k);
    for (int64_t v = begin; v < end; ++v) {
      const int found = tree.knn(vertices.row(v).data(), k, idx.data(), d2.data());
      Eigen::Vector3f c = Eigen::Vector3f::Zero();
      if (found > 0 && d2[0] <= 1e-16f) {
        c = point_colors.row(idx[0]);  // a coincident point: its colour (inverse distance is infinite)
      } else {
        float wsum = 0;
        for (int i = 0; i < found; ++i) {
          const float w = 1.0f / std::sqrt(d2[i]);
          c += w * Eigen::Vector3f(point_colors.row(idx[i]));
          wsum += w;
        }
        c /= std::max(wsum, 1e-12f);
      }
      for (int ch = 0; ch < 3; ++ch) out(v, ch) = static_cast<uint8_t>(std::lround(std::clamp(c[ch], 0.f, 1.f) * 255));
    }
  });
  return out;
}

std::vector<uint8_t> stray_candidates(const PosedComposite& posed) {
  const auto n = static_cast<size_t>(posed.points.rows());
  SPA_CHECK(posed.garment.size() == n && static_cast<size_t>(posed.labels.size()) == n,
            "stray candidates: {} points, {} garment flags, {} labels", n, posed.garment.size(), posed.labels.size());
  std::vector<uint8_t> candidate(n, 1);
  for (const int i : body::hand_vertex_ids(std::vector<int>(posed.labels.data(), posed.labels.data() + n)))
    candidate[static_cast<size_t>(i)] = posed.garment[static_cast<size_t>(i)];
  return candidate;
}

Mesh animate_frame(const CompositeAvatar& avatar, const body::SmplxModel& model, const body::SmplxParams& params,
                   const AnimateOptions& options, std::map<std::string, double>* stages, PosedComposite* posed_out) {
  std::map<std::string, double> local;
  auto& st = stages ? *stages : local;
  auto t = Clock::now();
  PosedComposite posed = pose_composite(avatar, model, params);
  st["pose"] += since(t);
  t = Clock::now();
  Mesh mesh;
  if (options.fixed) {
    mesh = fixed_topology_frame(*options.fixed, posed.points);  // colours are the rest mesh's
    st["mesh"] += since(t);
  } else {
    mesh::MesherStats mesher_stats;
    mesh = mesh::reconstruct_surface(posed.points, posed.normals, options.mesher, &mesher_stats);
    if (options.drop_strays && mesher_stats.voxel_size > 0) {
      mesh::StrayPieceOptions so;
      so.radius = 1.5 * mesher_stats.voxel_size;
      so.max_fraction = options.mesher.min_component_fraction;
      mesh::drop_stray_pieces(posed.points, stray_candidates(posed), so, &mesh);
    }
    st["mesh"] += since(t);
    t = Clock::now();
    mesh.colors = aggregate_vertex_colors(mesh.vertices, posed.points, posed.colors, options.color_neighbours);
    st["colour"] += since(t);
  }
  if (posed_out) *posed_out = std::move(posed);
  return mesh;
}

AnimateReport animate(const CompositeAvatar& avatar, const body::SmplxModel& model,
                      const std::vector<MotionFrame>& frames, const fs::path& out, const AnimateOptions& options) {
  SPA_CHECK(options.format == "ply" || options.format == "obj", "animate: unknown mesh format '{}'; valid: ply, obj",
            options.format);
  ensure_writable_dir(out);
  SPA_CHECK(options.shards >= 1 && options.shard >= 0 && options.shard < options.shards,
            "animate: shard {} of {} is out of range", options.shard, options.shards);
  AnimateReport report;
  const auto start = Clock::now();
  const int64_t n = static_cast<int64_t>(frames.size());
  const int64_t begin = n * options.shard / options.shards, end = n * (options.shard + 1) / options.shards;
  Progress progress("animate", end - begin);
  std::vector<Image> thumbs;
  std::future<void> pending;  // the previous frame's write + render, overlapping this frame's compute
  for (int64_t i = begin; i < end; ++i) {
    const MotionFrame& frame = frames[static_cast<size_t>(i)];
    PosedComposite posed;
    Mesh mesh = animate_frame(avatar, model, frame.params, options, &report.stage_seconds, &posed);
    if (pending.valid()) pending.get();  // rethrows a write failure of the previous frame
    const fs::path path = out / (file_stem(frame.name) + "." + options.format);
    report.meshes.push_back(path);
    pending = std::async(std::launch::async, [&, mesh = std::move(mesh), posed = std::move(posed), path]() {
      auto t = Clock::now();
      io::write_mesh(path, mesh);
      if (options.write_points) {
        Mesh pts;
        pts.vertices = posed.points;
        pts.normals = posed.normals;
        pts.labels = posed.labels;
        pts.colors = (posed.colors.array() * 255.f).round().cast<uint8_t>();
        io::write_ply(fs::path(path).replace_extension(".points.ply"), pts);
      }
      const double write_s = since(t);
      t = Clock::now();
      if (options.render) {
        render::RenderOptions ro;
        ro.width = ro.height = 384;
        Image img = render::render_mesh(mesh, ro);
        io::write_png(fs::path(path).replace_extension(".png"), img);
        thumbs.push_back(std::move(img));
      }
      report.stage_seconds["write"] += write_s;
      if (options.render) report.stage_seconds["render"] += since(t);
    });
    ++report.frames;
    progress.tick(1, frame.name);
  }
  if (pending.valid()) pending.get();
  progress.finish();
  report.seconds = since(start);
  report.avatar = avatar.root;
  if (options.shards == 1) write_animation_end(frames, out, options, report, &thumbs);
  if (options.verbose) {
    std::string line;
    for (const auto& [k, v] : report.stage_seconds) line += fmt::format(" {} {:.3f}s/frame", k, v / report.frames);
    log::info("animate: {} frames in {:.2f}s ({:.2f} frames/s);{}", report.frames, report.seconds,
              report.frames / std::max(report.seconds, 1e-9), line);
  }
  return report;
}

body::SmplxParams template_params(const CompositeAvatar& avatar, const body::SmplxModel& model) {
  const auto& a = *avatar.components.front().geometry;
  auto p = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  p.betas = a.mean_betas.to(torch::kCPU, torch::kFloat32).reshape({1, -1});
  if (a.template_body_pose.defined()) p.body_pose = a.template_body_pose.to(torch::kCPU, torch::kFloat32).reshape({1, 63});
  if (a.template_expression.defined())
    p.expression = a.template_expression.to(torch::kCPU, torch::kFloat32).reshape({1, -1});
  return p;
}

Mesh posed_avatar_mesh(const fs::path& avatar_dir, const fs::path& model_path, const fs::path& motion, int frame,
                       bool labelled_points) {
  const auto avatar = load_avatar_any(avatar_dir);
  const auto model = avatar.load_body_model(model_path);
  body::SmplxParams params;
  if (motion.empty()) {
    params = template_params(avatar, model);
  } else {
    const auto frames = load_motion(motion, model);
    SPA_CHECK(frame >= 0 && frame < static_cast<int>(frames.size()), "--frame {} is out of range: {} has {} frames",
              frame, motion.string(), frames.size());
    params = frames[static_cast<size_t>(frame)].params;
  }
  if (labelled_points) {
    const auto posed = pose_composite(avatar, model, params);
    Mesh m;
    m.vertices = posed.points;
    m.normals = posed.normals;
    m.labels = posed.labels;
    return m;
  }
  const AnimateOptions defaults;
  return animate_frame(avatar, model, params, defaults);
}

void finish_animation(const std::vector<MotionFrame>& frames, const fs::path& out, const AnimateOptions& options,
                      const AnimateReport& report) {
  write_animation_end(frames, out, options, report, nullptr);
}

}  // namespace spa::pipeline
