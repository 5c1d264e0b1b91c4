// What each libFuzzer target does with one input, shared by the fuzzers (fuzz_<target>.cpp) and
// by the replay test (tests/io/test_fuzz_replay.cpp), which runs every file of fuzz/corpus/<target>/
// and fuzz/regressions/<target>/ through the same function under a memory and a time limit.
// Each function parses, then re-serialises (and for some re-parses) what it decoded; any input
// must either succeed or throw spa::Error, which is swallowed here.
#pragma once
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/io/image_io.h"
#include "spa/io/npy.h"
#include "spa/io/npz.h"
#include "spa/io/obj.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"

namespace spa::fuzz {

inline void quiet_logs() {
  static const bool quiet = (spa::log::set_level(spa::log::Level::Quiet), true);
  (void)quiet;
}

// .npy parsing and conversion.
inline void one_npy(const uint8_t* data, size_t size) {
  try {
    const io::NpyArray a = io::parse_npy(data, size, "fuzz.npy");
    if (!a.is_object()) {
      (void)a.to_vector<double>();
      (void)a.to_vector<bool>();
      (void)io::serialize_npy(a);
    }
  } catch (const spa::Error&) {
  }
}

// .npz (zip) parsing, inflate and CRC checks, then the arrays and the ZIP64 writer.
inline void one_npz(const uint8_t* data, size_t size) {
  quiet_logs();
  try {
    std::vector<std::string> skipped;
    const io::NpzMap m = io::parse_npz(data, size, "fuzz.npz", &skipped);
    for (const auto& [k, a] : m) (void)a.to_vector<float>();
    (void)io::serialize_npz(m, {false, true});
  } catch (const spa::Error&) {
  }
}

// The pickle VM, then the writer on whatever was decoded, and the reader on that.
inline void one_pickle(const uint8_t* data, size_t size) {
  try {
    // Two out-of-band buffers so NEXT_BUFFER paths are reachable.
    static const std::vector<std::vector<uint8_t>> buffers = {{1, 2, 3, 4, 5, 6, 7, 8}, {}};
    io::PickleReadOptions opt;
    opt.buffers = &buffers;
    const io::PyValue v = io::parse_pickle(data, size, "fuzz.pkl", opt);
    const auto bytes = io::serialize_pickle(v);
    (void)io::parse_pickle(bytes, "roundtrip.pkl");
  } catch (const spa::Error&) {
  }
}

// PLY (ascii and binary) parsing, then both writers on the result.
inline void one_ply(const uint8_t* data, size_t size) {
  try {
    const Mesh m = io::parse_ply(data, size, "fuzz.ply");
    const std::string b = io::serialize_ply(m, true);
    (void)io::parse_ply(reinterpret_cast<const uint8_t*>(b.data()), b.size(), "roundtrip.ply");
    (void)io::serialize_ply(m, false);
  } catch (const spa::Error&) {
  }
}

// OBJ parsing (without MTL/texture files: no directory is given).
inline void one_obj(const uint8_t* data, size_t size) {
  quiet_logs();
  try {
    (void)io::parse_obj(std::string(reinterpret_cast<const char*>(data), size), "fuzz.obj");
  } catch (const spa::Error&) {
  }
}

// Image decoding (stb_image: PNG, JPEG, BMP, ...), then the PNG writer.
inline void one_image(const uint8_t* data, size_t size) {
  try {
    const Image im = io::decode_image(data, size, "fuzz.png");
    (void)io::encode_png(im);
  } catch (const spa::Error&) {
  }
}

using OneInput = void (*)(const uint8_t*, size_t);

// The function for a corpus folder name (npy, npz, pickle, ply, obj, image); nullptr if none.
inline OneInput target_named(const std::string& name) {
  struct Entry {
    const char* name;
    OneInput fn;
  };
  static const Entry kTargets[] = {{"npy", one_npy}, {"npz", one_npz},   {"pickle", one_pickle},
                                   {"ply", one_ply}, {"obj", one_obj}, {"image", one_image}};
  for (const Entry& e : kTargets)
    if (name == e.name) return e.fn;
  return nullptr;
}

}  // namespace spa::fuzz
