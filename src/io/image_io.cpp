// The one translation unit that compiles the stb implementations (STYLE: exactly one).
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include "spa/io/image_io.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#include <stb_image.h>
#include <stb_image_write.h>
#pragma GCC diagnostic pop

#include <cstring>
#include <limits>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/read_budget.h"

namespace spa::io {
namespace {

void check_image(const Image& im, const std::string& what) {
  SPA_CHECK(im.width > 0 && im.height > 0, "{}: empty image ({}x{})", what, im.width, im.height);
  SPA_CHECK(im.channels == 1 || im.channels == 3 || im.channels == 4, "{}: {} channels (expected 1, 3 or 4)", what,
            im.channels);
  SPA_CHECK(im.pixels.size() == static_cast<size_t>(im.width) * im.height * im.channels,
            "{}: {} bytes of pixels, expected {}x{}x{}", what, im.pixels.size(), im.width, im.height, im.channels);
}

void append_to_vector(void* ctx, void* data, int size) {
  auto* v = static_cast<std::vector<uint8_t>*>(ctx);
  v->insert(v->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
}

}  // namespace

Image decode_image(const uint8_t* bytes, size_t size, const std::string& name) {
  SPA_CHECK(size > 0 && size <= static_cast<size_t>(std::numeric_limits<int>::max()), "{}: empty or oversized image file ({} bytes)",
            name, size);
  int w = 0, h = 0, c = 0;
  SPA_CHECK(stbi_info_from_memory(bytes, static_cast<int>(size), &w, &h, &c), "{}: cannot decode image: {}", name,
            stbi_failure_reason() ? stbi_failure_reason() : "unknown format");
  SPA_CHECK(static_cast<int64_t>(w) * h <= (int64_t(1) << 28), "{}: image {}x{} is too large", name, w, h);
  const int want = c == 2 ? 4 : c;
  // stb holds the pixels (and for PNG the inflated rows) while we copy them: 3 copies at most.
  ReadMeter(kImageBudget, name, static_cast<int64_t>(size))
      .charge(static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * static_cast<uint64_t>(want), 3,
              fmt::format("decoding a {}x{} image with {} channels", w, h, want).c_str());
  unsigned char* px = stbi_load_from_memory(bytes, static_cast<int>(size), &w, &h, &c, want);
  SPA_CHECK(px != nullptr, "{}: cannot decode image: {}", name, stbi_failure_reason() ? stbi_failure_reason() : "?");
  Image im(w, h, want);
  std::memcpy(im.pixels.data(), px, im.pixels.size());
  stbi_image_free(px);
  return im;
}

Image read_image(const fs::path& path) {
  const auto bytes = read_file_bytes(path);
  return decode_image(bytes.data(), bytes.size(), path.string());
}

std::vector<uint8_t> encode_png(const Image& image) {
  check_image(image, "encode_png");
  std::vector<uint8_t> out;
  SPA_CHECK(stbi_write_png_to_func(append_to_vector, &out, image.width, image.height, image.channels,
                                   image.pixels.data(), image.width * image.channels),
            "encode_png: stb failed for a {}x{}x{} image", image.width, image.height, image.channels);
  return out;
}

void write_png(const fs::path& path, const Image& image) {
  check_image(image, path.string());
  const auto bytes = encode_png(image);
  write_bytes_atomic(path, bytes.data(), bytes.size());
}

void write_jpeg(const fs::path& path, const Image& image, int quality) {
  check_image(image, path.string());
  SPA_CHECK(quality >= 1 && quality <= 100, "{}: JPEG quality {} (expected 1..100)", path.string(), quality);
  const Image* src = &image;
  Image rgb;
  if (image.channels == 4) {  // JPEG has no alpha
    rgb = Image(image.width, image.height, 3);
    for (size_t i = 0, n = static_cast<size_t>(image.width) * image.height; i < n; ++i)
      std::memcpy(&rgb.pixels[i * 3], &image.pixels[i * 4], 3);
    src = &rgb;
  }
  std::vector<uint8_t> out;
  SPA_CHECK(stbi_write_jpg_to_func(append_to_vector, &out, src->width, src->height, src->channels, src->pixels.data(),
                                   quality),
            "{}: JPEG encoding failed", path.string());
  write_bytes_atomic(path, out.data(), out.size());
}

}  // namespace spa::io
