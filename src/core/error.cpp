#include "spa/core/error.h"

#include <filesystem>

namespace spa {

void throw_error(const char* file, int line, const std::string& message) {
  // The message comes first: it is what a user reads; the location helps a developer.
  throw Error(fmt::format("{} [{}:{}]", message, std::filesystem::path(file).filename().string(), line));
}

}  // namespace spa
