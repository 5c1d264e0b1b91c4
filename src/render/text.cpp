#include "spa/render/text.h"

#include <algorithm>
#include <cmath>
#include <vector>

// stb_easy_font is header-only with static functions (v1.1).
#include <stb_easy_font.h>

namespace spa::render {

void fill_rect(Image& img, int x0, int y0, int x1, int y1, const std::array<uint8_t, 3>& color) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, img.width);
  y1 = std::min(y1, img.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      uint8_t* p = img.at(x, y);
      if (img.channels >= 3) {
        p[0] = color[0], p[1] = color[1], p[2] = color[2];
        if (img.channels == 4) p[3] = 255;
      } else {
        p[0] = static_cast<uint8_t>((color[0] * 77 + color[1] * 150 + color[2] * 29) >> 8);
      }
    }
}

void draw_text(Image& img, int x, int y, const std::string& text, const std::array<uint8_t, 3>& color, int scale) {
  if (text.empty()) return;
  std::string s = text;  // stb_easy_font takes a mutable char*
  std::vector<char> buffer(std::max<size_t>(4096, text.size() * 400));
  const int quads = stb_easy_font_print(0, 0, s.data(), nullptr, buffer.data(), static_cast<int>(buffer.size()));
  // Each vertex: x, y, z (float) + 4 colour bytes = 16 bytes; 4 vertices per axis-aligned quad.
  for (int q = 0; q < quads; ++q) {
    float xmin = 1e9f, xmax = -1e9f, ymin = 1e9f, ymax = -1e9f;
    for (int v = 0; v < 4; ++v) {
      const float* p = reinterpret_cast<const float*>(buffer.data() + (q * 4 + v) * 16);
      xmin = std::min(xmin, p[0]), xmax = std::max(xmax, p[0]);
      ymin = std::min(ymin, p[1]), ymax = std::max(ymax, p[1]);
    }
    fill_rect(img, x + static_cast<int>(std::lround(xmin * scale)), y + static_cast<int>(std::lround(ymin * scale)),
              x + static_cast<int>(std::lround(xmax * scale)), y + static_cast<int>(std::lround(ymax * scale)), color);
  }
}

int text_width(const std::string& text, int scale) {
  std::string s = text;
  return stb_easy_font_width(s.data()) * scale;
}

int text_height(const std::string& text, int scale) {
  std::string s = text;
  return stb_easy_font_height(s.data()) * scale;
}

}  // namespace spa::render
