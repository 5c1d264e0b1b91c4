#include "spa/synth/synthetic_subject.h"

#include <cmath>
#include <sstream>

#include "atlas.h"
#include "clothing.h"
#include "scan_capture.h"
#include "spa/body/params_io.h"
#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/data/amass.h"
#include "spa/synth/pose_sequence.h"
#include "spa/data/regions.h"
#include "spa/core/rng.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/xhumans.h"
#include "spa/io/image_io.h"
#include "spa/io/npy.h"
#include "spa/io/obj.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"

namespace spa::synth {
using data::mouth_vertex_ids;
using data::write_amass_npz;
using data::xhumans_atlas_to_image;

namespace {

std::vector<std::string> split_csv(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::string frame_name(int f) { return fmt::format("{:05d}", f); }

// Drops the faces not kept and the vertices no kept face uses; remap[old] = new or -1. Kept
// vertices keep their relative order, so that a scan without holes has exactly the canonical
// vertex order (gt/ labels apply).
void compact(const MatX3i& faces, const std::vector<char>& keep, int64_t nv, MatX3i& out_faces, std::vector<int>& remap,
             std::vector<int>& kept_faces) {
  remap.assign(static_cast<size_t>(nv), -1);
  kept_faces.clear();
  for (int64_t f = 0; f < faces.rows(); ++f)
    if (keep[static_cast<size_t>(f)]) {
      kept_faces.push_back(static_cast<int>(f));
      for (int k = 0; k < 3; ++k) remap[static_cast<size_t>(faces(f, k))] = 0;
    }
  int next = 0;
  for (int& r : remap)
    if (r == 0) r = next++;
  out_faces.resize(static_cast<int64_t>(kept_faces.size()), 3);
  for (size_t i = 0; i < kept_faces.size(); ++i)
    for (int k = 0; k < 3; ++k) out_faces(static_cast<int64_t>(i), k) = remap[static_cast<size_t>(faces(kept_faces[i], k))];
}

io::PyValue float_array(const float* data, int64_t rows, int64_t cols) {
  return io::PyValue(io::make_npy<float>({rows, cols}, data));
}

body::SmplxParams params_from_sequence(const std::vector<PoseFrame>& seq, const torch::Tensor& betas,
                                       const body::SmplxModel& model) {
  const int64_t T = static_cast<int64_t>(seq.size()), ne = model.num_expression();
  body::SmplxParams p = body::SmplxParams::zeros(T, betas.size(1), ne);
  p.betas = betas.expand({T, betas.size(1)}).contiguous();
  const torch::Tensor ml = model.hands_mean_l().to(torch::kCPU, torch::kFloat);
  const torch::Tensor mr = model.hands_mean_r().to(torch::kCPU, torch::kFloat);
  auto put = [](torch::Tensor& dst, int64_t t, const float* src, int64_t n) {
    dst[t].copy_(torch::from_blob(const_cast<float*>(src), {n}, torch::kFloat));
  };
  for (int64_t t = 0; t < T; ++t) {
    const PoseFrame& f = seq[static_cast<size_t>(t)];
    put(p.global_orient, t, f.global_orient.data(), 3);
    put(p.transl, t, f.transl.data(), 3);
    put(p.body_pose, t, f.body_pose.data(), 63);
    put(p.jaw_pose, t, f.jaw_pose.data(), 3);
    put(p.leye_pose, t, f.leye_pose.data(), 3);
    put(p.reye_pose, t, f.reye_pose.data(), 3);
    put(p.left_hand_pose, t, f.left_hand_pose.data(), 45);
    put(p.right_hand_pose, t, f.right_hand_pose.data(), 45);
    if (ne > 0) put(p.expression, t, f.expression.data(), std::min<int64_t>(ne, static_cast<int64_t>(f.expression.size())));
  }
  // X-Humans stores hands relative to the hand mean (docs/METHOD.md section 12, "Conventions").
  p.left_hand_pose -= ml.view({1, 45});
  p.right_hand_pose -= mr.view({1, 45});
  return p;
}

const char* kReadme = R"(Ground truth of a synthetic subject (written by `spa make-subject`); a real data set cannot give it.

canonical_scan.ply  The clothed surface in the canonical pose (zero pose, the subject's mean
                    betas, no expression, no pose-dependent folds), before scanner noise and
                    holes. Vertex properties: label = semantic part 0..7 (head, body, left_arm,
                    right_arm, left_hand, right_hand, left_leg, right_leg; from the skinning
                    weights, body/parts.h), material (0 skin, 1 shirt, 2 trousers, 3 skirt,
                    4 hair, 5 shoes, 6 eye, 7 lips), thickness = garment offset along the body
                    normal in metres (0 on bare skin), red/green/blue = the procedural colours.
canonical_atlas.png The texture atlas shared by every frame's meshes_pkl / meshes_obj scan.

The posed scans are this surface skinned with the body model's transforms (plus pose-dependent
folds) and translated by the frame's transl; bare skin equals the posed SMPL-X surface.
)";

}  // namespace

void make_subject(const body::SmplxModel& model, const fs::path& model_path, const fs::path& out,
                  const SubjectOptions& o) {
  torch::NoGradGuard no_grad;
  SPA_CHECK(o.preset == "clothed" || o.preset == "clothed-loose" || o.preset == "minimal",
            "make_subject: unknown preset '{}' (expected clothed, clothed-loose or minimal)", o.preset);
  SPA_CHECK(o.train_takes >= 0 && o.test_takes >= 0 && o.train_takes + o.test_takes > 0,
            "make_subject: need at least one take (train_takes = {}, test_takes = {})", o.train_takes, o.test_takes);
  SPA_CHECK(o.frames >= 1 && o.test_frames >= 1, "make_subject: frames ({}) and test_frames ({}) must be >= 1", o.frames,
            o.test_frames);
  SPA_CHECK(o.noise_mm >= 0 && o.holes >= 0 && o.debris >= 0 && o.fold_scale >= 0,
            "make_subject: noise ({} mm), holes ({}), debris ({}) and fold_scale ({}) must be >= 0", o.noise_mm, o.holes,
            o.debris, o.fold_scale);
  const std::vector<std::string> formats = split_csv(o.formats);
  SPA_CHECK(!formats.empty(), "make_subject: no mesh formats given (use any of pkl, ply, obj)");
  bool want_pkl = false, want_ply = false, want_obj = false;
  for (const auto& f : formats) {
    SPA_CHECK(f == "pkl" || f == "ply" || f == "obj", "make_subject: unknown mesh format '{}' (expected pkl, ply or obj)", f);
    want_pkl |= f == "pkl", want_ply |= f == "ply", want_obj |= f == "obj";
  }
  ensure_writable_dir(out);

  // Subject shape: random betas (the fit a data set would give as the mean shape).
  Rng rng(o.seed, 5);
  const int64_t nb = model.num_betas();
  std::vector<float> betas_v(static_cast<size_t>(nb));
  for (int64_t i = 0; i < nb; ++i) betas_v[static_cast<size_t>(i)] = static_cast<float>(0.7 * o.shape_scale * rng.normal() / (1 + 0.3 * i));
  const torch::Tensor betas = torch::from_blob(betas_v.data(), {1, nb}, torch::kFloat).clone();
  write_text_atomic(out / "gender.txt", o.gender + "\n");
  io::write_npy(out / "mean_shape_smplx.npy", io::make_npy<float>({nb}, betas_v.data()));

  detail::ClothingOptions co;
  co.outfit = o.preset == "clothed" ? "trousers" : o.preset == "clothed-loose" ? "dress" : "none";
  co.target_faces = o.preset == "minimal" ? 0 : o.faces;
  co.seed = o.seed;
  co.fold_scale = static_cast<float>(o.fold_scale);
  const detail::ClothedTemplate tpl = build_clothed_template(model, betas, mouth_vertex_ids(model), co);
  const detail::AtlasLayout atlas = detail::layout_atlas(tpl.faces.rows(), o.atlas_size);
  const Image texture = detail::bake_atlas(tpl, atlas);
  {
    Mesh canon = detail::canonical_mesh(tpl);
    io::write_ply(out / "gt" / "canonical_scan.ply", canon);
    io::write_png(out / "gt" / "canonical_atlas.png", texture);
    write_text_atomic(out / "gt" / "README.txt", kReadme);
  }
  // X-Humans pickles the atlas flipped top-bottom (row 0 = v 0); the JPEG keeps the OBJ convention.
  const Image atlas_raw = xhumans_atlas_to_image(texture);
  const io::PyValue atlas_value(io::make_npy<uint8_t>({atlas_raw.height, atlas_raw.width, 3}, atlas_raw.pixels.data()));
  const MatX3i body_faces = to_matx3i(model.faces());
  // Capture scans keep the skirt's inside, which a rig sees in part and X-Humans scans carry.
  std::vector<char> skirt_faces(static_cast<size_t>(tpl.faces.rows()), 0);
  for (int64_t fi = 0; fi < tpl.faces.rows(); ++fi) {
    bool all = true;
    for (int kk = 0; kk < 3; ++kk) all = all && tpl.material[static_cast<size_t>(tpl.faces(fi, kk))] == detail::Skirt;
    skirt_faces[static_cast<size_t>(fi)] = all;
  }
  // The lowest rest point: every frame is lifted so that its lowest body point stands there.
  const float floor_y = tpl.skin_floor_y;

  const int64_t total = static_cast<int64_t>(o.train_takes) * o.frames + static_cast<int64_t>(o.test_takes) * o.test_frames;
  Progress progress("frames", total);
  Json takes_json = Json::array();
  for (int split = 0; split < 2; ++split) {
    const bool test = split == 1;
    const int ntakes = test ? o.test_takes : o.train_takes;
    for (int k = 0; k < ntakes; ++k) {
      const std::string take = fmt::format("Take{}", k + 1);
      const fs::path dir = out / (test ? "test" : "train") / take;
      PoseSequenceOptions po;
      po.seed = o.seed;
      po.test = test;
      po.take = k;
      po.frames = test ? o.test_frames : o.frames;
      po.fps = o.fps;
      po.num_expression = static_cast<int>(model.num_expression());
      po.amplitude = o.pose_amplitude;
      const std::vector<PoseFrame> seq = make_pose_sequence(po);
      body::SmplxParams params = params_from_sequence(seq, betas, model);
      body::SmplxOutput fwd = model.forward(params.to(model.device()));
      torch::Tensor verts = fwd.vertices.to(torch::kCPU, torch::kFloat);  // [T,V,3]
      // Ground contact: lift each frame so that its lowest body point is at the rest floor.
      const torch::Tensor lift = floor_y - std::get<0>(verts.select(2, 1).min(1));  // [T]
      params.transl.select(1, 1).add_(lift);
      verts.select(2, 1).add_(lift.view({-1, 1}));
      fwd.vertices = verts;
      const torch::Tensor A = fwd.A.to(torch::kCPU, torch::kFloat);
      const torch::Tensor body_pose = params.body_pose.contiguous();
      for (int64_t f = 0; f < params.batch(); ++f) {
        const std::string id = frame_name(static_cast<int>(f) + 1);
        body::SmplxOutput one;
        one.vertices = verts.slice(0, f, f + 1);
        one.A = A.slice(0, f, f + 1);
        const Eigen::Vector3f transl(params.transl[f][0].item<float>(), params.transl[f][1].item<float>(),
                                     params.transl[f][2].item<float>());
        MatX3f posed = detail::pose_clothed(tpl, one, body_pose[f].data_ptr<float>(), transl);
        // Scanner realism: holes (3 cm discs away from head and hands), then normal noise.
        Rng frame_rng(o.seed, 1000 + 100000ull * split + 1000ull * k + static_cast<uint64_t>(f));
        std::vector<char> keep(static_cast<size_t>(tpl.faces.rows()), 1);
        for (int h = 0; h < o.holes; ++h) {
          int64_t c = 0;
          for (int tries = 0; tries < 100; ++tries) {
            c = static_cast<int64_t>(frame_rng.below(static_cast<uint64_t>(posed.rows())));
            const int part = tpl.parts[c];
            if (part != 0 && part != 4 && part != 5) break;
          }
          const Eigen::RowVector3f centre = posed.row(c);
          for (int64_t fi = 0; fi < tpl.faces.rows(); ++fi)
            for (int kk = 0; kk < 3; ++kk)
              if ((posed.row(tpl.faces(fi, kk)) - centre).norm() < 0.03f) keep[static_cast<size_t>(fi)] = 0;
        }
        if (o.capture) {
          const std::vector<char> seen = detail::visible_faces(posed, tpl.faces, skirt_faces);
          for (size_t fi = 0; fi < keep.size(); ++fi) keep[fi] = keep[fi] && seen[fi];
        }
        Mesh scan;
        std::vector<int> remap, kept;
        compact(tpl.faces, keep, posed.rows(), scan.faces, remap, kept);
        int64_t nv = 0;
        for (int r : remap) nv += r >= 0;
        scan.vertices.resize(nv, 3);
        scan.colors.resize(nv, 3);
        scan.labels.resize(nv);
        for (int64_t v = 0; v < posed.rows(); ++v)
          if (remap[static_cast<size_t>(v)] >= 0) {
            scan.vertices.row(remap[static_cast<size_t>(v)]) = posed.row(v);
            scan.colors.row(remap[static_cast<size_t>(v)]) = tpl.colors.row(v);
            scan.labels[remap[static_cast<size_t>(v)]] = tpl.parts[v];
          }
        scan.normals = per_vertex_normals(scan.vertices, scan.faces);
        if (o.noise_mm > 0) {
          for (int64_t v = 0; v < nv; ++v)
            scan.vertices.row(v) += static_cast<float>(o.noise_mm * 1e-3 * frame_rng.normal()) * scan.normals.row(v);
          scan.normals = per_vertex_normals(scan.vertices, scan.faces);
        }
        if (o.capture) {
          detail::split_chart_seams(&scan);
          detail::add_debris(o.debris, frame_rng, &scan, &kept);
          detail::shuffle_order(frame_rng, &scan, &kept);
        }
        if (want_ply) {
          Mesh ply = scan;
          ply.labels.resize(0);  // real scans carry no labels; the ground truth is in gt/
          io::write_ply(dir / "meshes_ply" / fmt::format("mesh-f{}.ply", id), ply);
        }
        if (want_pkl || want_obj) {
          // One vertex per face corner, each with its atlas uv (the per-face atlas).
          const int64_t nf = scan.faces.rows();
          Mesh soup;
          soup.vertices.resize(3 * nf, 3);
          soup.normals.resize(3 * nf, 3);
          soup.uvs.resize(3 * nf, 2);
          soup.faces.resize(nf, 3);
          for (int64_t i = 0; i < nf; ++i)
            for (int kk = 0; kk < 3; ++kk) {
              soup.vertices.row(3 * i + kk) = scan.vertices.row(scan.faces(i, kk));
              soup.normals.row(3 * i + kk) = scan.normals.row(scan.faces(i, kk));
              soup.uvs.row(3 * i + kk) = atlas.uvs.row(3 * static_cast<int64_t>(kept[static_cast<size_t>(i)]) + kk);
              soup.faces(i, kk) = static_cast<int32_t>(3 * i + kk);
            }
          if (want_pkl) {
            io::PyValue d = io::PyValue::make_dict();
            d.set("vertices", float_array(soup.vertices.data(), soup.vertices.rows(), 3));
            d.set("normals", float_array(soup.normals.data(), soup.normals.rows(), 3));
            d.set("uvs", float_array(soup.uvs.data(), soup.uvs.rows(), 2));
            d.set("faces", io::PyValue(io::make_npy<int32_t>({nf, 3}, soup.faces.data())));
            io::write_pickle(dir / "meshes_pkl" / fmt::format("mesh-f{}.pkl", id), d);
            io::write_pickle(dir / "meshes_pkl" / fmt::format("atlas-f{}.pkl", id), atlas_value);
          }
          if (want_obj) {
            // OBJ keeps the welded vertices and indexes the per-corner uvs through face_uvs.
            Mesh obj = scan;
            obj.labels.resize(0);
            obj.colors.resize(0, 3);
            obj.uvs = soup.uvs;
            obj.face_uvs = soup.faces;
            obj.texture = texture;
            // X-Humans-style tools ship the atlas as JPEG: write it and point the MTL at it.
            const fs::path obj_path = dir / "meshes_obj" / fmt::format("mesh-f{}.obj", id);
            io::write_obj(obj_path, obj);
            const fs::path mtl = fs::path(obj_path).replace_extension(".mtl"), png = fs::path(obj_path).replace_extension(".png");
            const std::string png_name = png.filename().string(), jpg_name = fs::path(png).replace_extension(".jpg").filename().string();
            std::string text = read_file_text(mtl);
            const size_t at = text.find(png_name);
            SPA_CHECK(at != std::string::npos, "make_subject: {} does not reference {}", mtl.string(), png_name);
            text.replace(at, png_name.size(), jpg_name);
            io::write_jpeg(fs::path(obj_path).replace_extension(".jpg"), texture, 95);
            write_text_atomic(mtl, text);
            fs::remove(png);
          }
        }
        // The SMPL-X fit: exactly the params that posed the scan, and the posed body.
        const body::SmplxParams pf = params.index(f);
        body::save_params_pkl(dir / "SMPLX" / fmt::format("mesh-f{}_smplx.pkl", id), pf);
        Mesh body_mesh;
        body_mesh.vertices = to_matx3f(verts[f]);
        body_mesh.faces = body_faces;
        body_mesh.normals = per_vertex_normals(body_mesh.vertices, body_mesh.faces);
        io::write_ply(dir / "SMPLX" / fmt::format("mesh-f{}_smplx.ply", id), body_mesh);
        progress.tick();
      }
      if (o.preset == "minimal")
        write_amass_npz(out / "amass" / (test ? "test" : "train") / (take + "_stageii.npz"), params, model, o.fps);
      takes_json.push_back(Json{{"split", test ? "test" : "train"}, {"take", take}, {"frames", params.batch()}});
    }
  }
  progress.finish();
  Json meta;
  meta["generator"] = "spa make-subject";
  meta["model"] = model_path.string();
  meta["preset"] = o.preset;
  meta["seed"] = o.seed;
  meta["faces"] = tpl.faces.rows();
  meta["scan_vertices"] = tpl.num_vertices();
  meta["atlas_size"] = texture.width;
  meta["noise_mm"] = o.noise_mm;
  meta["holes"] = o.holes;
  meta["fold_scale"] = o.fold_scale;
  meta["capture"] = o.capture;
  if (o.capture) meta["debris"] = o.debris;
  meta["fps"] = o.fps;
  meta["formats"] = o.formats;
  meta["betas"] = betas_v;
  meta["takes"] = takes_json;
  write_json_file(out / "subject.json", meta);
  log::info("make-subject: {} ({} faces per scan, {} frames) in {}", o.preset, tpl.faces.rows(), total, out.string());
}

}  // namespace spa::synth
