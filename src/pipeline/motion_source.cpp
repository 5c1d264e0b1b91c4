#include "spa/pipeline/motion_source.h"

#include <algorithm>
#include <stdexcept>

#include "spa/body/params_io.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/data/amass.h"
#include "spa/data/xhumans.h"
#include "spa/io/npz.h"

namespace spa::pipeline {
namespace {

// The scan belonging to SMPL-X fit `id` in a take folder, in the loaders' order of preference.
fs::path take_scan(const fs::path& take, const std::string& id) {
  for (const auto& candidate : {take / "meshes_ply" / ("mesh-f" + id + ".ply"), take / "meshes_obj" / ("mesh-f" + id + ".obj"),
                                take / "meshes_pkl" / ("mesh-f" + id + ".pkl")}) {
    std::error_code ec;
    if (fs::exists(candidate, ec)) return candidate;
  }
  return {};
}

void read_take(const fs::path& take, const std::string& prefix, const body::SmplxModel& model,
               std::vector<MotionFrame>& out) {
  std::vector<std::pair<std::string, fs::path>> fits;
  for (const auto& e : fs::directory_iterator(take / "SMPLX")) {
    if (e.path().extension() != ".pkl") continue;
    const std::string id = data::xhumans_frame_id(e.path());
    if (!id.empty()) fits.emplace_back(id, e.path());
  }
  std::sort(fits.begin(), fits.end());
  for (const auto& [id, path] : fits)
    out.push_back({prefix + id, body::load_params(path, model), take_scan(take, id)});
}

}  // namespace

FrameRange FrameRange::parse(const std::string& text) {
  FrameRange r;
  if (text.empty()) return r;
  const auto colon = text.find(':');
  // The whole text of each side must be the number: "0:48:16" or "2x" are errors, not "0:48" or "2".
  auto whole_number = [](const std::string& s) {
    size_t used = 0;
    const int64_t v = std::stoll(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  };
  try {
    if (colon == std::string::npos) {
      r.first = whole_number(text);
      r.last = r.first + 1;
    } else {
      if (colon > 0) r.first = whole_number(text.substr(0, colon));
      if (colon + 1 < text.size()) r.last = whole_number(text.substr(colon + 1));
    }
  } catch (const std::exception&) {
    SPA_THROW("frame range '{}' is not of the form A:B (B exclusive; either side may be empty)", text);
  }
  SPA_CHECK(r.first >= 0 && (r.last < 0 || r.last > r.first), "frame range '{}' is empty or negative", text);
  return r;
}

bool is_motion_sequence(const fs::path& source) { return body::is_params_sequence(source); }

double motion_frame_rate(const fs::path& source, double fallback) {
  std::error_code ec;
  if (fs::is_directory(source, ec) || source.extension() != ".npz") return fallback;
  const auto z = io::read_npz(source);
  for (const char* key : {"mocap_frame_rate", "mocap_framerate"}) {
    auto it = z.find(key);
    if (it == z.end()) continue;
    const auto v = it->second.to_vector<double>();
    SPA_CHECK(v.size() == 1 && v[0] > 0, "'{}': {} must be one positive number, got {} values{}", source.string(), key,
              v.size(), v.empty() ? "" : fmt::format(" (first {})", v[0]));
    return v[0];
  }
  return fallback;
}

std::vector<MotionFrame> load_motion(const fs::path& source, const body::SmplxModel& model, const FrameRange& range) {
  std::error_code ec;
  SPA_CHECK(fs::exists(source, ec), "motion source '{}' does not exist", source.string());
  std::vector<MotionFrame> frames;
  if (fs::is_directory(source)) {
    if (fs::is_directory(source / "SMPLX")) {
      read_take(source, "", model, frames);
    } else {
      // A split folder (train/ or test/): every take in name order; else a folder of params files.
      std::vector<fs::path> takes, params;
      for (const auto& e : fs::directory_iterator(source)) {
        const std::string ext = e.path().extension().string();
        if (e.is_directory() && fs::is_directory(e.path() / "SMPLX")) takes.push_back(e.path());
        if (e.is_regular_file() && (ext == ".json" || ext == ".pkl" || ext == ".npz")) params.push_back(e.path());
      }
      std::sort(takes.begin(), takes.end());
      std::sort(params.begin(), params.end());
      SPA_CHECK(!takes.empty() || !params.empty(),
                "motion source '{}' is a folder without SMPLX/, without take folders that have one and without "
                "params files (.json / .pkl / .npz)",
                source.string());
      for (const auto& t : takes) read_take(t, t.filename().string() + "/", model, frames);
      if (takes.empty())
        for (const auto& f : params) frames.push_back({f.stem().string(), body::load_params(f, model), {}});
    }
  } else if (is_motion_sequence(source)) {
    // AMASS / GRAB sequence (a single-frame params .npz has X-Humans keys instead).
    const auto seq = data::read_amass_npz(source, model);
    for (size_t i = 0; i < seq.size(); ++i) frames.push_back({fmt::format("frame_{:05}", i), seq[i], {}});
  } else {
    frames.push_back({source.stem().string(), body::load_params(source, model), {}});
  }
  SPA_CHECK(!frames.empty(), "motion source '{}' has no frames", source.string());
  const int64_t n = static_cast<int64_t>(frames.size());
  const int64_t last = range.last < 0 ? n : std::min(range.last, n);
  SPA_CHECK(range.first < last, "frame range {}:{} selects nothing from '{}' ({} frames)", range.first, range.last,
            source.string(), n);
  return std::vector<MotionFrame>(frames.begin() + range.first, frames.begin() + last);
}

}  // namespace spa::pipeline
