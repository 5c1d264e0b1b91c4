#include "spa/data/xhumans.h"

#include <cstring>
#include <algorithm>
#include <cctype>
#include <cmath>

#include "spa/body/params_io.h"
#include "spa/data/atlas_convention.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/regions.h"
#include "spa/io/npy.h"
#include "spa/io/obj.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"

namespace spa::data {
namespace {

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  size_t i = 0;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  return s.substr(i);
}

// Files of `dir` whose names match mesh-fNNNNN<suffix>, by frame id.
std::map<std::string, fs::path> frames_in(const fs::path& dir, const std::string& suffix) {
  std::map<std::string, fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    if (name.rfind("mesh-f", 0) != 0) continue;
    const std::string id = name.substr(6, name.size() - 6 - suffix.size());
    if (id.empty() || !std::all_of(id.begin(), id.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      continue;
    out[id] = e.path();
  }
  return out;
}

std::vector<FrameRef> index_split(const fs::path& split_dir, const XHumansOptions& opt, std::string& format_used) {
  std::vector<FrameRef> refs;
  if (!fs::is_directory(split_dir)) return refs;
  std::vector<fs::path> takes;
  for (const auto& e : fs::directory_iterator(split_dir))
    if (e.is_directory()) takes.push_back(e.path());
  std::sort(takes.begin(), takes.end());
  for (const fs::path& take : takes) {
    const std::string take_name = take.filename().string();
    std::string fmt = opt.mesh_format;
    if (fmt == "auto") {
      fmt = fs::is_directory(take / "meshes_pkl") ? "pkl"
            : fs::is_directory(take / "meshes_ply") ? "ply"
            : fs::is_directory(take / "meshes_obj") ? "obj"
                                                    : "";
      SPA_CHECK(!fmt.empty(), "X-Humans take {}: no meshes_pkl/, meshes_ply/ or meshes_obj/ folder", take.string());
    }
    SPA_CHECK(fmt == "pkl" || fmt == "ply" || fmt == "obj", "X-Humans: unknown mesh format '{}' (expected auto, pkl, ply or obj)",
              fmt);
    const fs::path mesh_dir = take / ("meshes_" + fmt), smplx_dir = take / "SMPLX";
    SPA_CHECK(fs::is_directory(mesh_dir), "X-Humans take {}: missing folder {}", take.string(), mesh_dir.string());
    SPA_CHECK(fs::is_directory(smplx_dir), "X-Humans take {}: missing folder {}", take.string(), smplx_dir.string());
    const auto meshes = frames_in(mesh_dir, "." + fmt);
    const auto params = frames_in(smplx_dir, "_smplx.pkl");
    SPA_CHECK(!meshes.empty(), "X-Humans take {}: no mesh-fNNNNN.{} files in {}", take.string(), fmt, mesh_dir.string());
    for (const auto& [id, path] : meshes)
      SPA_CHECK(params.count(id), "X-Humans: mesh {} has no SMPL-X partner {} (frames are matched by id)", path.string(),
                (smplx_dir / ("mesh-f" + id + "_smplx.pkl")).string());
    for (const auto& [id, path] : params)
      SPA_CHECK(meshes.count(id), "X-Humans: SMPL-X fit {} has no mesh partner {}", path.string(),
                (mesh_dir / ("mesh-f" + id + "." + fmt)).string());
    for (const auto& [id, path] : meshes) {
      FrameRef r;
      r.mesh = path;
      r.params = params.at(id);
      r.take = take_name;
      r.frame_id = id;
      if (fmt == "pkl") {
        r.texture = mesh_dir / ("atlas-f" + id + ".pkl");
        SPA_CHECK(fs::is_regular_file(r.texture), "X-Humans: mesh {} has no texture atlas {}", path.string(),
                  r.texture.string());
      }
      refs.push_back(std::move(r));
    }
    if (format_used.empty()) format_used = fmt;
    else if (format_used != fmt) format_used = "mixed";
  }
  return refs;
}

// A numeric array under `key` with `cols` columns (shape (R, cols)), converted to T.
template <class T>
std::vector<T> get_rows(const io::PyValue& d, const std::string& key, int cols, const fs::path& file, int64_t* rows,
                        bool required = true) {
  const io::PyValue* v = d.get(key);
  if (!v || v->is_none()) {
    SPA_CHECK(!required, "{}: key '{}' is missing (keys present: {})", file.string(), key, fmt::join(d.keys(), ", "));
    *rows = 0;
    return {};
  }
  SPA_CHECK(v->kind() == io::PyValue::Kind::Array, "{}: key '{}' is a {}, expected a numpy array of shape (N, {})",
            file.string(), key, v->kind_name(), cols);
  const io::NpyArray& a = v->as_array();
  SPA_CHECK(a.kind() == 'f' || a.kind() == 'i' || a.kind() == 'u', "{}: key '{}' has dtype {}, expected a numeric array",
            file.string(), key, a.descr);
  SPA_CHECK(a.shape.size() == 2 && a.shape[1] == cols, "{}: key '{}' has shape {}, expected (N, {})", file.string(), key,
            a.shape_str(), cols);
  *rows = a.shape[0];
  return a.to_vector<T>();
}

}  // namespace

Image xhumans_atlas_to_image(const Image& raw) {
  Image out = raw;
  const size_t row = static_cast<size_t>(raw.width) * static_cast<size_t>(raw.channels);
  for (int y = 0; y < raw.height; ++y)
    std::memcpy(out.pixels.data() + static_cast<size_t>(raw.height - 1 - y) * row,
                raw.pixels.data() + static_cast<size_t>(y) * row, row);
  return out;
}

std::string xhumans_frame_id(const fs::path& file) {
  std::string name = file.filename().string();
  if (name.rfind("mesh-f", 0) != 0) return "";
  name = name.substr(6);
  size_t n = 0;
  while (n < name.size() && std::isdigit(static_cast<unsigned char>(name[n]))) ++n;
  return name.substr(0, n);
}

XHumansSubject open_xhumans(const fs::path& root, const XHumansOptions& opt) {
  SPA_CHECK(fs::is_directory(root), "X-Humans subject {}: not a folder", root.string());
  XHumansSubject s;
  s.root = root;
  const fs::path gender = root / "gender.txt", shape = root / "mean_shape_smplx.npy";
  SPA_CHECK(fs::is_regular_file(gender), "X-Humans subject {}: missing {}", root.string(), gender.string());
  SPA_CHECK(fs::is_regular_file(shape), "X-Humans subject {}: missing {}", root.string(), shape.string());
  s.gender = trim(read_file_text(gender));
  const io::NpyArray betas = io::read_npy(shape);
  SPA_CHECK((betas.shape.size() == 1 || (betas.shape.size() == 2 && betas.shape[0] == 1)) && betas.numel() > 0 &&
                (betas.kind() == 'f'),
            "{}: mean shape has shape {} and dtype {}, expected float (nb,) or (1, nb)", shape.string(), betas.shape_str(),
            betas.descr);
  s.mean_betas = betas.to_vector<float>();
  for (size_t i = 0; i < s.mean_betas.size(); ++i)
    SPA_CHECK(std::isfinite(s.mean_betas[i]), "{}: mean shape value {} is not finite", shape.string(), i);
  SPA_CHECK(fs::is_directory(root / "train") || fs::is_directory(root / "test"),
            "X-Humans subject {}: neither train/ nor test/ exists", root.string());
  s.train = index_split(root / "train", opt, s.mesh_format);
  s.test = index_split(root / "test", opt, s.mesh_format);
  if (opt.check_atlas) check_atlas_convention(s);
  return s;
}

std::optional<AtlasConventionReport> check_atlas_convention(const XHumansSubject& s) {
  for (const auto* split : {&s.train, &s.test})
    for (const FrameRef& r : *split) {
      if (r.texture.empty()) continue;
      const fs::path ply = r.mesh.parent_path().parent_path() / "meshes_ply" / ("mesh-f" + r.frame_id + ".ply");
      if (!fs::is_regular_file(ply)) continue;
      try {
        const Mesh textured = read_xhumans_pkl_mesh(r.mesh, r.texture), colored = io::read_ply(ply);
        if (!colored.has_colors()) return std::nullopt;
        AtlasConventionReport rep = compare_atlas_with_vertex_colors(textured, colored);
        if (rep.disagrees())
          log::warn("{}: its colours disagree with the vertex colours of {} (mean error {:.3f} read by the X-Humans "
                    "convention, row v (H-1) of the pickled array); the atlas matches when read {} (error {:.3f}). "
                    "Fix the atlas files, or train from meshes_ply (config {{\"mesh_format\": \"ply\"}})",
                    r.texture.string(), ply.string(), rep.as_read().mean_error, rep.best().name, rep.best().mean_error);
        return rep;
      } catch (const Error& e) {
        log::debug("atlas convention check skipped for {}: {}", r.mesh.string(), e.what());
        return std::nullopt;
      }
    }
  return std::nullopt;
}

Mesh read_xhumans_pkl_mesh(const fs::path& mesh_pkl, const fs::path& atlas_pkl) {
  const io::PyValue d = io::read_pickle(mesh_pkl);
  SPA_CHECK(d.kind() == io::PyValue::Kind::Dict, "{}: expected a dict of numpy arrays, got a {}", mesh_pkl.string(),
            d.kind_name());
  Mesh m;
  int64_t nv = 0, nf = 0, nn = 0, nt = 0;
  const std::vector<float> v = get_rows<float>(d, "vertices", 3, mesh_pkl, &nv);
  const std::vector<int32_t> f = get_rows<int32_t>(d, "faces", 3, mesh_pkl, &nf);
  const std::vector<float> n = get_rows<float>(d, "normals", 3, mesh_pkl, &nn, false);
  const std::vector<float> uv = get_rows<float>(d, "uvs", 2, mesh_pkl, &nt, false);
  SPA_CHECK(nv > 0 && nf > 0, "{}: empty mesh ({} vertices, {} faces)", mesh_pkl.string(), nv, nf);
  m.vertices = Eigen::Map<const MatX3f>(v.data(), nv, 3);
  m.faces = Eigen::Map<const MatX3i>(f.data(), nf, 3);
  if (nn) {
    SPA_CHECK(nn == nv, "{}: key 'normals' has {} rows, expected {} (one per vertex)", mesh_pkl.string(), nn, nv);
    m.normals = Eigen::Map<const MatX3f>(n.data(), nn, 3);
  }
  if (nt) {
    SPA_CHECK(nt == nv, "{}: key 'uvs' has {} rows, expected {} (one per vertex)", mesh_pkl.string(), nt, nv);
    // X-Avatar's preprocessing clips uvs to [0, 1] before the lookup; so do we.
    m.uvs = Eigen::Map<const MatX2f>(uv.data(), nt, 2).cwiseMax(0.0f).cwiseMin(1.0f);
  }
  if (!atlas_pkl.empty()) {
    const io::PyValue a = io::read_pickle(atlas_pkl);
    SPA_CHECK(a.kind() == io::PyValue::Kind::Array, "{}: expected a numpy image array, got a {}", atlas_pkl.string(),
              a.kind_name());
    const io::NpyArray& img = a.as_array();
    SPA_CHECK(img.shape.size() == 3 && (img.shape[2] == 3 || img.shape[2] == 4) && img.shape[0] > 0 && img.shape[1] > 0,
              "{}: atlas has shape {}, expected (H, W, 3) or (H, W, 4)", atlas_pkl.string(), img.shape_str());
    SPA_CHECK(img.kind() == 'u' || img.kind() == 'f', "{}: atlas dtype {} is not uint8 or float", atlas_pkl.string(), img.descr);
    Image raw(static_cast<int>(img.shape[1]), static_cast<int>(img.shape[0]), static_cast<int>(img.shape[2]));
    if (img.kind() == 'u') {
      raw.pixels = img.to_vector<uint8_t>();
    } else {  // float images in 0..1
      const std::vector<float> px = img.to_vector<float>();
      for (size_t i = 0; i < px.size(); ++i)
        raw.pixels[i] = static_cast<uint8_t>(std::clamp(std::lround(px[i] * 255.0f), 0L, 255L));
    }
    // X-Humans convention (docs/DATA_CONVENTIONS.md): row 0 of the pickled array is v = 0, the
    // opposite of an image file; flip once so that m.texture follows the OBJ convention like
    // every other texture spa holds.
    m.texture = xhumans_atlas_to_image(raw);
  }
  validate_mesh(m, mesh_pkl.string());
  return m;
}

ScanFrame load_frame(const FrameRef& ref, const body::SmplxModel& model, const LoadFrameOptions& opt) {
  ScanFrame fr;
  fr.take = ref.take;
  fr.frame_id = ref.frame_id;
  const std::string ext = ref.mesh.extension().string();
  SPA_CHECK(fs::is_regular_file(ref.mesh), "X-Humans frame {}/{}: mesh file {} is missing", ref.take, ref.frame_id,
            ref.mesh.string());
  SPA_CHECK(fs::is_regular_file(ref.params), "X-Humans frame {}/{}: SMPL-X file {} is missing", ref.take, ref.frame_id,
            ref.params.string());
  if (ext == ".pkl") fr.scan = read_xhumans_pkl_mesh(ref.mesh, ref.texture);
  else if (ext == ".ply") fr.scan = io::read_ply(ref.mesh);
  else if (ext == ".obj") fr.scan = io::read_obj(ref.mesh);
  else SPA_THROW("X-Humans frame {}: unsupported mesh extension '{}' (expected .pkl, .ply or .obj)", ref.mesh.string(), ext);
  SPA_CHECK(fr.scan.num_vertices() > 0 && fr.scan.num_faces() > 0, "{}: empty mesh ({} vertices, {} faces)",
            ref.mesh.string(), fr.scan.num_vertices(), fr.scan.num_faces());
  validate_mesh(fr.scan, ref.mesh.string());
  if (!fr.scan.has_normals()) fr.scan.normals = per_vertex_normals(fr.scan.vertices, fr.scan.faces);
  fr.params = body::load_params(ref.params, model);
  SPA_CHECK(fr.params.batch() == 1, "{}: holds {} parameter sets, expected 1 per frame", ref.params.string(),
            fr.params.batch());
  if (opt.regions) {
    torch::NoGradGuard no_grad;
    const MatX3f posed = to_matx3f(model.forward(fr.params.to(model.device())).vertices[0]);
    fr.regions = region_labels(fr.scan.vertices, posed, smplx_vertex_regions(model));
  }
  return fr;
}

}  // namespace spa::data
