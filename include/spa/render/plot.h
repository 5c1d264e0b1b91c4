// Line plots for loss curves (train logs, README figures): axes with "nice" ticks and labels,
// optional log-scale y, grid, legend, title. Text is stb_easy_font (render/text.h).
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "spa/core/image.h"
#include "spa/render/renderer.h"

namespace spa::render {

struct Series {
  std::string name;          // legend entry
  std::vector<double> x, y;  // same length; x empty = 0, 1, 2, ...; non-finite (and, on log y, <= 0) points are gaps
  std::optional<Rgb> color;  // default: label_color(index of the series)
};

struct PlotOptions {
  int width = 800, height = 500;
  bool log_y = false;
  std::string title, x_label = "step", y_label;
  int line_width = 2;  // pixels
  bool legend = true;  // top-right corner of the plot area
  Rgb background = {255, 255, 255};
};

// Where the data went: the plot area in pixels and the axis ranges (after rounding to ticks).
struct PlotFrame {
  int left = 0, top = 0, right = 0, bottom = 0;  // plot area [left, right] x [top, bottom]
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;         // axis ranges (log_y: of log10 y)
  bool log_y = false;
  // Pixel position (column, row) of data point (x, y); row 0 at the top.
  Eigen::Vector2d to_pixel(double x, double y) const;
};

// At least one series with at least one drawable point. `frame` (optional) receives the layout.
Image plot_curves(const std::vector<Series>& series, const PlotOptions& options, PlotFrame* frame = nullptr);

}  // namespace spa::render
