// File helpers: whole-file reads and atomic writes (temporary file + rename), so that a crash or
// a bad input never leaves a half-written output in place of a good one.
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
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

// The rule of every verb whose output is a folder: no verb deletes a folder it was not asked to.
// `dir` must be absent or an empty folder; anything else is refused with a one-line spa::Error
// naming `dir` and --force. With `force` set:
//  - `own` given (files only this verb writes there, e.g. "composition.json"): a folder holding
//    one of them is this verb's earlier output, which --force replaces: the function returns true
//    and the caller removes it with remove_output_dir (once its inputs have been read). A folder
//    holding none of them is still refused.
//  - `own` empty: the verb writes into the folder (files of the same names are overwritten,
//    nothing is removed); returns false.
// A path that exists and is not a folder is always refused. `verb` names the command in the
// message ("spa compose"). Returns false when there is nothing to remove.
bool require_new_or_empty_output_dir(const fs::path& dir, bool force, std::string_view verb,
                                     const std::vector<std::string>& own = {});

// True when `dir` holds one of the `own` files (see require_new_or_empty_output_dir).
bool holds_own_output(const fs::path& dir, const std::vector<std::string>& own);

// Removes the folder `dir` that require_new_or_empty_output_dir let --force replace. Checks the
// `own` files again, and refuses the root, the current folder and any folder above it.
void remove_output_dir(const fs::path& dir, std::string_view verb, const std::vector<std::string>& own);

}  // namespace spa
