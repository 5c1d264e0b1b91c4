#include "spa/core/fs.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>

#include "spa/core/error.h"

namespace spa {

std::vector<uint8_t> read_file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  SPA_CHECK(in.good(), "cannot open '{}' for reading: {}", path.string(),
            fs::exists(path) ? "permission denied or not a file" : "no such file");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<size_t>(in.tellg());
  in.seekg(0);
  std::vector<uint8_t> bytes(size);
  if (size) in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  SPA_CHECK(in.good() || size == 0, "error while reading '{}'", path.string());
  return bytes;
}

std::string read_file_text(const fs::path& path) {
  const auto bytes = read_file_bytes(path);
  return std::string(bytes.begin(), bytes.end());
}

void write_file_atomic(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  static std::atomic<int> counter{0};
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  const fs::path tmp = path.parent_path() /
                       ("." + path.filename().string() + ".tmp" + std::to_string(getpid()) + "_" +
                        std::to_string(counter++));
  try {
    write(tmp);
    fs::rename(tmp, path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void write_bytes_atomic(const fs::path& path, const void* data, size_t size) {
  write_file_atomic(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    SPA_CHECK(out.good(), "cannot open '{}' for writing", tmp.string());
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    SPA_CHECK(out.good(), "error while writing '{}' (disk full?)", tmp.string());
  });
}

void write_text_atomic(const fs::path& path, const std::string& text) {
  write_bytes_atomic(path, text.data(), text.size());
}

void ensure_writable_dir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  SPA_CHECK(!ec && fs::is_directory(dir), "cannot create output folder '{}': {}", dir.string(), ec.message());
  const fs::path probe = dir / (".spa_write_probe_" + std::to_string(getpid()));
  {
    std::ofstream out(probe);
    SPA_CHECK(out.good(), "output folder '{}' is not writable", dir.string());
  }
  fs::remove(probe, ec);
}

}  // namespace spa
