// Text on images with stb_easy_font (a tiny vector font made of axis-aligned quads), rasterised
// here so plots and captions need no font files. Glyphs are about 7 units tall; `scale` multiplies.
#pragma once
#include <array>
#include <string>

#include "spa/core/image.h"

namespace spa::render {

// Draws ASCII `text` with its top-left corner at (x, y) pixels; clipped to the image.
void draw_text(Image& image, int x, int y, const std::string& text, const std::array<uint8_t, 3>& color,
               int scale = 1);
// Size in pixels of `text` drawn at `scale`.
int text_width(const std::string& text, int scale = 1);
int text_height(const std::string& text, int scale = 1);

// Fills the rectangle [x0, x1) x [y0, y1), clipped.
void fill_rect(Image& image, int x0, int y0, int x1, int y1, const std::array<uint8_t, 3>& color);

}  // namespace spa::render
