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

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>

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

// Debian's stb_image 2.27 trusts a JPEG DHT segment's 16 code counts: their sum may reach 4080,
// and stbi__build_huffman then writes past its 257-entry size table (and the values after it)
// inside the decoder's heap struct (fuzz_image found it; stb 2.28 rejects n > 256). So every
// DHT table stb would read is checked first, walking the markers as stb does: between segments
// stb skips to the next 0xFF; after SOS, entropy-coded data runs to the first 0xFF followed by a
// byte other than 0x00 and the restart markers 0xD0..0xD7.
void check_jpeg_huffman_tables(const uint8_t* b, size_t n, const std::string& name) {
  if (n < 2 || b[0] != 0xFF || b[1] != 0xD8) return;
  size_t p = 2;
  while (p < n) {
    while (p < n && b[p] != 0xFF) ++p;  // junk between segments
    while (p < n && b[p] == 0xFF) ++p;  // fill bytes
    if (p >= n) return;
    const uint8_t m = b[p++];
    if (m == 0xD9) return;                                    // EOI
    if (m == 0x00 || m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // no length
    if (p + 2 > n) return;
    const size_t len = (size_t(b[p]) << 8) | b[p + 1];
    if (len < 2) return;
    if (m == 0xC4) {
      // stb reads tables while the segment has bytes left, even one whose 17-byte header runs
      // past the segment (or past the file: stb then reads zeros).
      for (size_t q = p + 2; q < p + len && q < n;) {
        size_t count = 0;
        for (size_t i = 0; i < 16 && q + 1 + i < n; ++i) count += b[q + 1 + i];
        SPA_CHECK(count <= 256, "{}: corrupt JPEG: a Huffman table (DHT) declares {} codes, at most 256 are possible",
                  name, count);
        q += 17 + count;
      }
    }
    p = std::min(n, p + len);
    if (m == 0xDA) {  // SOS: skip the entropy-coded data
      while (p + 1 < n && !(b[p] == 0xFF && b[p + 1] != 0x00 && !(b[p + 1] >= 0xD0 && b[p + 1] <= 0xD7))) ++p;
    }
  }
}

void append_to_vector(void* ctx, void* data, int size) {
  auto* v = static_cast<std::vector<uint8_t>*>(ctx);
  v->insert(v->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
}

}  // namespace

Image decode_image(const uint8_t* bytes, size_t size, const std::string& name) {
  SPA_CHECK(size > 0 && size <= static_cast<size_t>(std::numeric_limits<int>::max()), "{}: empty or oversized image file ({} bytes)",
            name, size);
  check_jpeg_huffman_tables(bytes, size, name);
  int w = 0, h = 0, c = 0;
  SPA_CHECK(stbi_info_from_memory(bytes, static_cast<int>(size), &w, &h, &c), "{}: cannot decode image: {}", name,
            stbi_failure_reason() ? stbi_failure_reason() : "unknown format");
  // fuzz_image: a BMP may declare a height of 0 and still "decode" (fuzz/regressions/image/).
  SPA_CHECK(w > 0 && h > 0 && c >= 1 && c <= 4, "{}: image has no pixels ({}x{}, {} channels)", name, w, h, c);
  SPA_CHECK(static_cast<int64_t>(w) * h <= (int64_t(1) << 28), "{}: image {}x{} is too large", name, w, h);
  const int want = c == 2 ? 4 : c;
  // stb holds the pixels (and for PNG the inflated rows) while we copy them: 3 copies at most.
  ReadMeter(kImageBudget, name, static_cast<int64_t>(size))
      .charge(static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * static_cast<uint64_t>(want), 3,
              fmt::format("decoding a {}x{} image with {} channels", w, h, want).c_str());
  const int iw = w, ih = h;
  std::unique_ptr<unsigned char, void (*)(void*)> px(
      stbi_load_from_memory(bytes, static_cast<int>(size), &w, &h, &c, want), stbi_image_free);
  SPA_CHECK(px != nullptr, "{}: cannot decode image: {}", name, stbi_failure_reason() ? stbi_failure_reason() : "?");
  SPA_CHECK(w == iw && h == ih, "{}: image header says {}x{}, the decoder produced {}x{}", name, iw, ih, w, h);
  Image im(w, h, want);
  std::memcpy(im.pixels.data(), px.get(), im.pixels.size());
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
