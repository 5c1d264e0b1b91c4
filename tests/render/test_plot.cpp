#include <gtest/gtest.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/render/plot.h"

using namespace spa;
using namespace spa::render;

namespace {
bool is(const Image& img, int x, int y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return false;
  const uint8_t* p = img.at(x, y);
  return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}
// Does a pixel of colour c lie within `r` pixels of (x, y)?
bool near_colour(const Image& img, const Eigen::Vector2d& p, const Rgb& c, int r) {
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (is(img, static_cast<int>(std::floor(p.x())) + dx, static_cast<int>(std::floor(p.y())) + dy, c)) return true;
  return false;
}
int64_t count_colour(const Image& img, const Rgb& c) {
  int64_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += is(img, x, y, c);
  return n;
}
}  // namespace

TEST(Plot, CurvePixelsLieWhereExpected) {
  Series s{"loss", {}, {}, Rgb{200, 0, 0}};
  for (int i = 0; i <= 20; ++i) s.x.push_back(i * 0.5), s.y.push_back(10 - i * 0.5);
  PlotOptions o;
  o.width = 400, o.height = 300, o.title = "training", o.y_label = "loss";
  PlotFrame f;
  const Image img = plot_curves({s}, o, &f);
  ASSERT_EQ(img.width, 400);
  ASSERT_EQ(img.height, 300);
  // Axis ranges cover the data and the area is inside the image.
  EXPECT_LE(f.x0, 0);
  EXPECT_GE(f.x1, 10);
  EXPECT_LE(f.y0, 0);
  EXPECT_GE(f.y1, 10);
  EXPECT_GT(f.left, 0);
  EXPECT_LT(f.right, 400);
  EXPECT_GT(f.top, 0);
  EXPECT_LT(f.bottom, 300);
  // The line passes through every data point and between them, and nowhere far from it.
  for (double x = 0; x <= 10; x += 0.25) EXPECT_TRUE(near_colour(img, f.to_pixel(x, 10 - x), {200, 0, 0}, 1)) << x;
  for (double x = 1; x <= 9; x += 1) {
    EXPECT_FALSE(near_colour(img, f.to_pixel(x, 10 - x) + Eigen::Vector2d(0, 15), {200, 0, 0}, 2)) << x;
    EXPECT_FALSE(near_colour(img, f.to_pixel(x, 10 - x) - Eigen::Vector2d(0, 15), {200, 0, 0}, 2)) << x;
  }
  // The legend swatch is the only other place with the colour; text and axes are drawn (dark pixels).
  int64_t dark = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) dark += img.at(x, y)[0] < 60 && img.at(x, y)[1] < 60;
  EXPECT_GT(dark, 500);
}

TEST(Plot, LogScaleMakesExponentialsStraight) {
  Series s{"exp", {}, {}, Rgb{0, 0, 200}};
  for (int i = 0; i <= 40; ++i) s.x.push_back(i * 0.1), s.y.push_back(std::pow(10.0, -i * 0.1));
  s.y.push_back(0);  // not drawable on a log axis: a gap, not an error
  s.x.push_back(4.1);
  PlotOptions o;
  o.width = 320, o.height = 240, o.log_y = true, o.legend = false;
  PlotFrame f;
  const Image img = plot_curves({s}, o, &f);
  EXPECT_DOUBLE_EQ(f.y0, -4);
  EXPECT_DOUBLE_EQ(f.y1, 0);
  const Eigen::Vector2d a = f.to_pixel(0, 1), b = f.to_pixel(4, 1e-4);
  EXPECT_NEAR(a.y(), f.top, 1e-9);
  EXPECT_NEAR(b.y(), f.bottom, 1e-9);
  for (double t = 0.1; t < 1; t += 0.1) EXPECT_TRUE(near_colour(img, a + t * (b - a), {0, 0, 200}, 1)) << t;
}

TEST(Plot, SeveralSeriesGetDistinctDefaultColours) {
  Series a{"a", {}, {3, 2, 1, 0.5}, std::nullopt}, b{"b", {}, {1, 1.5, 2, 2.5}, std::nullopt};
  const Image img = plot_curves({a, b}, {});
  EXPECT_GT(count_colour(img, label_color(0)), 50);
  EXPECT_GT(count_colour(img, label_color(1)), 50);
}

TEST(Plot, BadInputsGiveClearErrors) {
  EXPECT_THROW(plot_curves({}, {}), Error);
  Series bad{"bad", {1, 2}, {1, 2, 3}, std::nullopt};
  EXPECT_THROW(plot_curves({bad}, {}), Error);
  PlotOptions log;
  log.log_y = true;
  try {
    plot_curves({Series{"neg", {}, {-1, 0}, std::nullopt}}, log);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("log scale needs y > 0"), std::string::npos) << e.what();
  }
}
