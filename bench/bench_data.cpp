// `spa bench data`: time to load one scan frame in each X-Humans mesh format, and to sample
// 51,200 oriented points (docs/METHOD.md section 5, N per frame) from a 100k-face scan, against
// Open3D's samplers on the same mesh in the same run; and reading the body model's npz (issue #23)
// against zlib, which numpy.load and spa before libdeflate used, on the same DEFLATE streams.

#include <libdeflate.h>
#include <zlib.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/synth/synthetic_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"
#include "spa/data/prefetch.h"
#include "spa/data/regions.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/synth/synthetic_subject.h"
#include "spa/data/xhumans.h"
#include "spa/io/npz.h"
#include "spa/mesh/open3d_plugin.h"

namespace spa::bench {
namespace {

// Each array's .npy bytes as one raw DEFLATE stream (what an npz member holds), zlib level 6.
std::vector<std::pair<std::vector<uint8_t>, size_t>> deflate_members(const io::NpzMap& arrays) {
  std::vector<std::pair<std::vector<uint8_t>, size_t>> out;
  for (const auto& [key, a] : arrays) {
    const std::vector<uint8_t> raw = io::serialize_npy(a);
    z_stream zs{};
    SPA_CHECK(deflateInit2(&zs, 6, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK, "deflateInit2");
    std::vector<uint8_t> packed(deflateBound(&zs, raw.size()));
    zs.next_in = const_cast<Bytef*>(raw.data());
    zs.avail_in = static_cast<uInt>(raw.size());
    zs.next_out = packed.data();
    zs.avail_out = static_cast<uInt>(packed.size());
    SPA_CHECK(deflate(&zs, Z_FINISH) == Z_STREAM_END, "deflate of member '{}'", key);
    packed.resize(zs.total_out);
    deflateEnd(&zs);
    out.push_back({std::move(packed), raw.size()});
  }
  return out;
}

// The reference: zlib's inflate into a zero-filled std::vector, one member after the other.
void inflate_zlib(const std::vector<std::pair<std::vector<uint8_t>, size_t>>& members) {
  for (const auto& [packed, n] : members) {
    std::vector<uint8_t> out(n);
    z_stream zs{};
    inflateInit2(&zs, -MAX_WBITS);
    zs.next_in = const_cast<Bytef*>(packed.data());
    zs.avail_in = static_cast<uInt>(packed.size());
    zs.next_out = out.data();
    zs.avail_out = static_cast<uInt>(n);
    SPA_CHECK(inflate(&zs, Z_FINISH) == Z_STREAM_END, "zlib inflate");
    inflateEnd(&zs);
  }
}

// What npz.cpp does per member: libdeflate into an uninitialised buffer (serial here, to compare
// the inflaters; read_npz also spreads the members over the cores).
void inflate_libdeflate(const std::vector<std::pair<std::vector<uint8_t>, size_t>>& members) {
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  for (const auto& [packed, n] : members) {
    io::ByteBuffer out(n);
    SPA_CHECK(libdeflate_deflate_decompress(d, packed.data(), packed.size(), out.data(), n, nullptr) ==
                  LIBDEFLATE_SUCCESS,
              "libdeflate inflate");
  }
  libdeflate_free_decompressor(d);
}

}  // namespace

int bench_data(const Args& args) {
  CLI::App app{"Times frame loading (pkl, ply, obj) and oriented point sampling against Open3D", "spa bench data"};
  std::string model_path, work;  // default resolved after parsing, so that --help is the same everywhere
  int64_t faces = 100000, points = 51200;
  int reps = 5;
  app.add_option("--model", model_path, "SMPL-X model file (default: the synthetic model, seed 0)");
  app.add_option("--faces", faces, "scan faces")->capture_default_str();
  app.add_option("--points", points, "points sampled per frame")->capture_default_str();
  app.add_option("--reps", reps, "timed repetitions (median reported)")->capture_default_str();
  app.add_option("--work", work, "scratch folder for the generated subject (default: spa_bench_data in the temp folder)");
  cli::CommonOptions common;
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);
  if (work.empty()) work = (fs::temp_directory_path() / "spa_bench_data").string();

  body::SmplxModel model;
  if (model_path.empty()) {
    model = body::SmplxModel::from_npz(synth::make_synthetic_model({}), "synthetic(seed 0)");
    model_path = "synthetic(seed 0)";
  } else {
    model = body::SmplxModel::load(model_path);
  }
  const fs::path root = fs::path(work) / "subject";
  // An earlier run's subject is the benchmark's own (subject.json in it); nothing else is removed.
  if (require_new_or_empty_output_dir(root, true, "spa bench data", {"subject.json"}))
    remove_output_dir(root, "spa bench data", {"subject.json"});
  synth::SubjectOptions so;
  so.train_takes = 1, so.test_takes = 0, so.frames = 1, so.faces = faces, so.formats = "pkl,ply,obj";
  const double make_s = time_it([&] { synth::make_subject(model, model_path, root, so); }, 1, false).median_s;
  const data::XHumansSubject pkl = data::open_xhumans(root, {"pkl"}), ply = data::open_xhumans(root, {"ply"}),
                             obj = data::open_xhumans(root, {"obj"});
  data::ScanFrame frame;
  Table t({"step", "ours (ms)", "reference", "reference (ms)", "ratio ref/ours"});
  auto ms = [](double s) { return fmt::format("{:.1f}", s * 1e3); };
  const Timing load_pkl = time_it([&] { frame = data::load_frame(pkl.train.at(0), model); }, reps);
  const Timing load_ply = time_it([&] { data::load_frame(ply.train.at(0), model); }, reps);
  const Timing load_obj = time_it([&] { data::load_frame(obj.train.at(0), model); }, reps);
  const Mesh scan_ply = data::load_frame(ply.train.at(0), model).scan;
  std::printf("scan: %lld faces, %lld vertices (ply), %lld (pkl, split per corner); generated in %.1f s\n",
              static_cast<long long>(scan_ply.num_faces()), static_cast<long long>(scan_ply.num_vertices()),
              static_cast<long long>(frame.scan.num_vertices()), make_s);

  // Open3D (its plugin, spa/mesh/open3d_plugin.h) on the same (welded, vertex-coloured) mesh.
  const mesh::Open3dApi& o3d_api = mesh::open3d_api();
  std::unique_ptr<void, void (*)(void*)> o3d(
      o3d_api.mesh_create(scan_ply.vertices, scan_ply.colors, scan_ply.normals, scan_ply.faces), o3d_api.mesh_free);
  const Timing ours_u = time_it([&] { geometry::sample_surface(scan_ply, points, 1); }, reps);
  const Timing ours_tex = time_it([&] { geometry::sample_surface(frame.scan, points, 1); }, reps);
  const Timing o3d_u = time_it([&] { o3d_api.sample_uniform(o3d.get(), points); }, reps);
  const Timing ours_e = time_it([&] { geometry::sample_surface_even(scan_ply, points, 1); }, std::max(1, reps / 2));
  const Timing o3d_e = time_it([&] { o3d_api.sample_poisson_disk(o3d.get(), points); },
                               std::max(1, reps / 2));
  const geometry::SurfaceSamples s = geometry::sample_surface(scan_ply, points, 1);
  const std::vector<int> table = data::smplx_vertex_regions(model);
  torch::Tensor posed_t;
  {
    torch::NoGradGuard ng;
    posed_t = model.forward(frame.params).vertices[0].contiguous();
  }
  MatX3f posed(posed_t.size(0), 3);
  std::memcpy(posed.data(), posed_t.data_ptr<float>(), sizeof(float) * static_cast<size_t>(posed_t.numel()));
  const Timing regions = time_it([&] { data::region_labels(s.points, posed, table); }, reps);

  t.add({"load frame, meshes_pkl + atlas", ms(load_pkl.median_s), "", "", ""});
  t.add({"load frame, meshes_ply", ms(load_ply.median_s), "", "", ""});
  t.add({"load frame, meshes_obj + MTL + JPEG", ms(load_obj.median_s), "", "", ""});
  t.add({fmt::format("sample {} area-weighted (vertex colours)", points), ms(ours_u.median_s),
         "Open3D SamplePointsUniformly", ms(o3d_u.median_s), fmt::format("{:.2f}", o3d_u.median_s / ours_u.median_s)});
  t.add({fmt::format("sample {} area-weighted (texture atlas)", points), ms(ours_tex.median_s),
         "Open3D SamplePointsUniformly", ms(o3d_u.median_s), fmt::format("{:.2f}", o3d_u.median_s / ours_tex.median_s)});
  t.add({fmt::format("sample {} even (sample elimination)", points), ms(ours_e.median_s),
         "Open3D SamplePointsPoissonDisk", ms(o3d_e.median_s), fmt::format("{:.2f}", o3d_e.median_s / ours_e.median_s)});
  t.add({fmt::format("region labels of {} points", points), ms(regions.median_s), "", "", ""});

  // The body model file (issue #23): its members inflated by libdeflate vs zlib, and the whole read.
  const io::NpzMap model_arrays = synth::make_synthetic_model({});
  const fs::path model_file = fs::path(work) / "model.npz";
  io::write_npz(model_file, model_arrays);
  const auto members = deflate_members(model_arrays);
  size_t bytes = 0;
  for (const auto& m : members) bytes += m.second;
  const Timing inf_ours = time_it([&] { inflate_libdeflate(members); }, reps);
  const Timing inf_zlib = time_it([&] { inflate_zlib(members); }, reps);
  const Timing read_ours = time_it([&] { io::read_npz(model_file); }, reps);
  t.add({fmt::format("inflate the default model's members ({:.0f} MB), serial", bytes / 1e6), ms(inf_ours.median_s),
         "zlib inflate, zero-filled buffers", ms(inf_zlib.median_s), fmt::format("{:.2f}", inf_zlib.median_s / inf_ours.median_s)});
  t.add({"read_npz of that model (file read, parallel inflate, CRC, parse)", ms(read_ours.median_s),
         "zlib inflate alone, serial", ms(inf_zlib.median_s), fmt::format("{:.2f}", inf_zlib.median_s / read_ours.median_s)});
  std::printf("%s\n", machine_line().c_str());
  t.print();
  return 0;
}

}  // namespace spa::bench
