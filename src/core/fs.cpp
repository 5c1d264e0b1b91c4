#include "spa/core/fs.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "spa/core/error.h"
#include "spa/core/log.h"

namespace spa {

std::vector<uint8_t> read_file_bytes(const fs::path& path) {
  // O_NONBLOCK: opening a FIFO does not wait for a writer; then only regular files are read (a FIFO
  // or a device such as /dev/zero would block or never end, a directory has no bytes).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  SPA_CHECK(fd >= 0, "cannot open '{}' for reading: {}", path.string(),
            errno == ENOENT ? "no such file" : std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  SPA_CHECK(::fstat(fd, &st) == 0, "cannot stat '{}': {}", path.string(), std::strerror(errno));
  SPA_CHECK(S_ISREG(st.st_mode), "cannot read '{}': it is {}, not a regular file", path.string(),
            S_ISDIR(st.st_mode) ? "a directory" : S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISCHR(st.st_mode) ? "a character device"
            : S_ISBLK(st.st_mode) ? "a block device" : S_ISSOCK(st.st_mode) ? "a socket" : "a special file");
  const auto size = static_cast<size_t>(st.st_size);
  std::vector<uint8_t> bytes(size);
  size_t got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd, bytes.data() + got, size - got);
    if (n < 0 && errno == EINTR) continue;
    SPA_CHECK(n >= 0, "error while reading '{}': {}", path.string(), std::strerror(errno));
    if (n == 0) break;  // shrunk while reading
    got += static_cast<size_t>(n);
  }
  bytes.resize(got);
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

namespace {

// "a", "a or b", "a, b or c"
std::string one_of(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return s;
}

}  // namespace

bool holds_own_output(const fs::path& dir, const std::vector<std::string>& own) {
  std::error_code ec;
  for (const auto& f : own)
    if (fs::exists(dir / f, ec)) return true;
  return false;
}

bool require_new_or_empty_output_dir(const fs::path& dir, bool force, std::string_view verb,
                                     const std::vector<std::string>& own) {
  std::error_code ec;
  const auto status = fs::status(dir, ec);
  if (!fs::exists(status)) return false;
  SPA_CHECK(fs::is_directory(status), "{}: output '{}' exists and is not a folder; choose a new or empty folder",
            verb, dir.string());
  if (fs::directory_iterator(dir, ec) == fs::directory_iterator() && !ec) return false;
  SPA_CHECK(!ec, "{}: cannot read output folder '{}': {}", verb, dir.string(), ec.message());
  if (own.empty()) {
    SPA_CHECK(force,
              "{}: output folder '{}' is not empty; choose a new or empty folder, or pass --force to write into it "
              "(files of the same names are overwritten, nothing is removed)",
              verb, dir.string());
    return false;
  }
  SPA_CHECK(force,
            "{}: output folder '{}' is not empty; choose a new or empty folder, or pass --force to replace an earlier "
            "{} output (a folder with {})",
            verb, dir.string(), verb, one_of(own));
  SPA_CHECK(holds_own_output(dir, own),
            "{} --force: output folder '{}' is not empty and is not an earlier {} output (no {} in it); --force "
            "replaces only those: choose a new or empty folder",
            verb, dir.string(), verb, one_of(own));
  return true;
}

void remove_output_dir(const fs::path& dir, std::string_view verb, const std::vector<std::string>& own) {
  SPA_CHECK(!own.empty() && holds_own_output(dir, own), "{}: will not remove '{}': it is not an earlier {} output",
            verb, dir.string(), verb);
  std::error_code ec;
  fs::path target = fs::weakly_canonical(fs::absolute(dir), ec);
  if (target.filename().empty()) target = target.parent_path();  // "out/"
  SPA_CHECK(!ec, "{}: cannot resolve output folder '{}': {}", verb, dir.string(), ec.message());
  const fs::path cwd = fs::current_path(ec);
  const auto [end, _] = std::mismatch(target.begin(), target.end(), cwd.begin(), cwd.end());
  SPA_CHECK(!ec && end != target.end() && target != target.root_path(),
            "{}: will not replace '{}': it is the current folder or holds it; choose another output folder", verb,
            dir.string());
  fs::remove_all(dir, ec);
  SPA_CHECK(!ec, "{}: cannot remove the earlier output '{}': {}", verb, dir.string(), ec.message());
  log::info("{}: replaced the earlier output '{}' (--force)", verb, dir.string());
}

}  // namespace spa
