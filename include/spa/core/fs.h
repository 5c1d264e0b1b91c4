// File helpers: whole-file reads and atomic writes (temporary file + rename), so that a crash or
// a bad input never leaves a half-written output in place of a good one.
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace spa {

namespace fs = std::filesystem;

// Reads a whole file; throws spa::Error naming the path if it is missing or unreadable.
std::vector<uint8_t> read_file_bytes(const fs::path& path);
std::string read_file_text(const fs::path& path);

// Calls write(tmp) with a temporary path in the same directory, then renames it onto `path`.
// If write throws, the temporary is removed and `path` is untouched. Creates parent folders.
void write_file_atomic(const fs::path& path, const std::function<void(const fs::path& tmp)>& write);
void write_bytes_atomic(const fs::path& path, const void* data, size_t size);
void write_text_atomic(const fs::path& path, const std::string& text);

// Throws a clear error if `dir` cannot be created or written (checked before long jobs start).
void ensure_writable_dir(const fs::path& dir);

}  // namespace spa
