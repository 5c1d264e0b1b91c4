#include "spa/render/plot.h"

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "spa/render/text.h"

namespace spa::render {

Eigen::Vector2d PlotFrame::to_pixel(double x, double y) const {
  const double v = log_y ? std::log10(y) : y;
  return {left + (x - x0) / (x1 - x0) * (right - left), bottom - (v - y0) / (y1 - y0) * (bottom - top)};
}

namespace {

// 1-2-5 steps: about `target` intervals over [lo, hi].
double nice_step(double range, int target) {
  const double raw = range / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
}

std::string tick_label(double v, double step) {
  if (std::abs(v) < step * 1e-9) v = 0;  // avoid "-0" and 1e-17 from accumulated steps
  return fmt::format("{:.4g}", v);
}

void put(Image& img, int x, int y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  uint8_t* p = img.at(x, y);
  p[0] = c[0], p[1] = c[1], p[2] = c[2];
}

// Thick segment as a union of discs along it, clipped to [cx0, cx1] x [cy0, cy1].
void draw_segment(Image& img, Eigen::Vector2d a, Eigen::Vector2d b, int width, const Rgb& c, int cx0, int cy0, int cx1,
                  int cy1) {
  const double len = (b - a).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(len * 2)));
  const double r = 0.5 * width;
  for (int s = 0; s <= steps; ++s) {
    const Eigen::Vector2d p = a + (b - a) * (double(s) / steps);
    for (int y = static_cast<int>(std::floor(p.y() - r)); y <= static_cast<int>(std::ceil(p.y() + r)); ++y)
      for (int x = static_cast<int>(std::floor(p.x() - r)); x <= static_cast<int>(std::ceil(p.x() + r)); ++x) {
        if (x < cx0 || x > cx1 || y < cy0 || y > cy1) continue;
        const double dx = x + 0.5 - p.x(), dy = y + 0.5 - p.y();
        if (dx * dx + dy * dy <= std::max(r * r, 0.5)) put(img, x, y, c);
      }
  }
}

}  // namespace

Image plot_curves(const std::vector<Series>& series, const PlotOptions& o, PlotFrame* frame_out) {
  SPA_CHECK(o.width >= 64 && o.height >= 64, "plot_curves: image must be at least 64x64, got {}x{}", o.width, o.height);
  SPA_CHECK(o.line_width >= 1, "plot_curves: line_width must be >= 1, got {}", o.line_width);
  SPA_CHECK(!series.empty(), "plot_curves: no series to plot");
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  auto usable = [&](double x, double y) { return std::isfinite(x) && std::isfinite(y) && (!o.log_y || y > 0); };
  for (size_t s = 0; s < series.size(); ++s) {
    const Series& S = series[s];
    SPA_CHECK(S.x.empty() || S.x.size() == S.y.size(), "plot_curves: series '{}' has {} x values but {} y values",
              S.name, S.x.size(), S.y.size());
    for (size_t i = 0; i < S.y.size(); ++i) {
      const double x = S.x.empty() ? double(i) : S.x[i], y = S.y[i];
      if (!usable(x, y)) continue;
      const double v = o.log_y ? std::log10(y) : y;
      xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, v), ymax = std::max(ymax, v);
    }
  }
  SPA_CHECK(std::isfinite(xmin), "plot_curves: no drawable points in {} series{}", series.size(),
            o.log_y ? " (log scale needs y > 0)" : "");
  if (xmax - xmin <= 0) xmin -= 0.5, xmax += 0.5;
  if (ymax - ymin <= 0) {  // a flat curve: give it a band around its value
    const double pad = o.log_y ? 0.5 : (ymin != 0 ? std::abs(ymin) * 0.1 : 0.5);
    ymin -= pad, ymax += pad;
  }

  PlotFrame f;
  f.log_y = o.log_y;
  const double xstep = nice_step(xmax - xmin, 6);
  f.x0 = std::floor(xmin / xstep) * xstep, f.x1 = std::ceil(xmax / xstep) * xstep;
  double ystep;
  if (o.log_y) {
    f.y0 = std::floor(ymin), f.y1 = std::ceil(ymax);
    if (f.y1 <= f.y0) f.y1 = f.y0 + 1;
    ystep = std::max(1.0, std::ceil((f.y1 - f.y0) / 8));  // whole decades
  } else {
    ystep = nice_step(ymax - ymin, 6);
    f.y0 = std::floor(ymin / ystep) * ystep, f.y1 = std::ceil(ymax / ystep) * ystep;
  }

  // Layout: text scale grows with the image so labels stay legible on large figures.
  const int ts = std::max(1, std::min(o.width, o.height) / 300);
  std::vector<std::pair<double, std::string>> yticks;
  for (double v = f.y0; v <= f.y1 + ystep * 1e-6; v += ystep)
    yticks.emplace_back(v, o.log_y ? fmt::format("1e{}", static_cast<int>(std::lround(v))) : tick_label(v, ystep));
  int ylab_w = 0;
  for (const auto& t : yticks) ylab_w = std::max(ylab_w, text_width(t.second, ts));
  const int th = text_height("0", ts);
  f.left = 10 * ts + ylab_w + 6 * ts;
  f.right = o.width - 16 * ts;
  f.top = 10 * ts + (o.title.empty() ? 0 : th + 8 * ts) + (o.y_label.empty() ? 0 : th + 4 * ts);
  f.bottom = o.height - (8 * ts + th + 6 * ts) - (o.x_label.empty() ? 0 : th + 6 * ts);
  SPA_CHECK(f.right - f.left >= 16 && f.bottom - f.top >= 16, "plot_curves: {}x{} is too small for the labels", o.width,
            o.height);

  Image img(o.width, o.height, 3);
  fill_rect(img, 0, 0, o.width, o.height, o.background);
  const Rgb grid{225, 225, 225}, axis{0, 0, 0}, text{20, 20, 20};
  // Grid and tick labels.
  for (const auto& [v, label] : yticks) {
    const int y = static_cast<int>(std::lround(f.bottom - (v - f.y0) / (f.y1 - f.y0) * (f.bottom - f.top)));
    fill_rect(img, f.left, y, f.right + 1, y + 1, grid);
    fill_rect(img, f.left - 4 * ts, y, f.left, y + 1, axis);
    draw_text(img, f.left - 6 * ts - text_width(label, ts), y - th / 2, label, text, ts);
  }
  for (double v = f.x0; v <= f.x1 + xstep * 1e-6; v += xstep) {
    const int x = static_cast<int>(std::lround(f.left + (v - f.x0) / (f.x1 - f.x0) * (f.right - f.left)));
    fill_rect(img, x, f.top, x + 1, f.bottom + 1, grid);
    fill_rect(img, x, f.bottom, x + 1, f.bottom + 4 * ts, axis);
    const std::string label = tick_label(v, xstep);
    draw_text(img, x - text_width(label, ts) / 2, f.bottom + 7 * ts, label, text, ts);
  }
  fill_rect(img, f.left, f.top, f.left + 1, f.bottom + 1, axis);
  fill_rect(img, f.left, f.bottom, f.right + 1, f.bottom + 1, axis);
  if (!o.title.empty()) draw_text(img, (o.width - text_width(o.title, ts)) / 2, 8 * ts, o.title, axis, ts);
  if (!o.y_label.empty()) draw_text(img, 10 * ts, f.top - th - 4 * ts, o.y_label, text, ts);
  if (!o.x_label.empty())
    draw_text(img, (f.left + f.right - text_width(o.x_label, ts)) / 2, o.height - 6 * ts - th, o.x_label, text, ts);

  // Curves; a non-usable point breaks the line.
  for (size_t s = 0; s < series.size(); ++s) {
    const Series& S = series[s];
    const Rgb c = S.color ? *S.color : label_color(static_cast<int>(s));
    bool have_prev = false;
    Eigen::Vector2d prev;
    for (size_t i = 0; i < S.y.size(); ++i) {
      const double x = S.x.empty() ? double(i) : S.x[i], y = S.y[i];
      if (!usable(x, y)) {
        have_prev = false;
        continue;
      }
      const Eigen::Vector2d p = f.to_pixel(x, y);
      draw_segment(img, have_prev ? prev : p, p, o.line_width, c, f.left, f.top, f.right, f.bottom);
      prev = p, have_prev = true;
    }
  }

  // Legend: swatch + name per series, in a framed box in the top-right corner.
  if (o.legend) {
    int lw = 0;
    for (const Series& S : series) lw = std::max(lw, text_width(S.name, ts));
    const int row = th + 6 * ts, bw = lw + 34 * ts, bh = static_cast<int>(series.size()) * row + 6 * ts;
    const int bx = f.right - bw - 6 * ts, by = f.top + 6 * ts;
    fill_rect(img, bx, by, bx + bw, by + bh, o.background);
    fill_rect(img, bx, by, bx + bw, by + 1, axis);
    fill_rect(img, bx, by + bh - 1, bx + bw, by + bh, axis);
    fill_rect(img, bx, by, bx + 1, by + bh, axis);
    fill_rect(img, bx + bw - 1, by, bx + bw, by + bh, axis);
    for (size_t s = 0; s < series.size(); ++s) {
      const Rgb c = series[s].color ? *series[s].color : label_color(static_cast<int>(s));
      const int y = by + 6 * ts + static_cast<int>(s) * row;
      fill_rect(img, bx + 6 * ts, y + th / 2 - o.line_width / 2, bx + 24 * ts, y + th / 2 - o.line_width / 2 + o.line_width, c);
      draw_text(img, bx + 28 * ts, y, series[s].name, text, ts);
    }
  }
  if (frame_out) *frame_out = f;
  return img;
}

}  // namespace spa::render
