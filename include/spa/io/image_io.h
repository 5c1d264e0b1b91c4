// PNG / JPEG (and whatever else stb_image decodes: BMP, TGA, ...) read; PNG and JPEG write.
// Budget (read_budget.h, kImageBudget): 64 x file bytes + 256 MiB for 3 x the decoded pixels
// (ours and stb's working copies), checked from the header before stb decodes; at most 2^28
// pixels in any case.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "spa/core/image.h"

namespace spa::io {

namespace fs = std::filesystem;

// 1 (grey), 3 (RGB) or 4 (RGBA) channels as stored (grey+alpha becomes RGBA).
Image read_image(const fs::path& path);
Image decode_image(const uint8_t* bytes, size_t size, const std::string& name);

// Atomic writes; throw spa::Error for empty images or channel counts other than 1, 3, 4.
void write_png(const fs::path& path, const Image& image);
void write_jpeg(const fs::path& path, const Image& image, int quality = 92);  // alpha is dropped
std::vector<uint8_t> encode_png(const Image& image);

}  // namespace spa::io
