#include <gtest/gtest.h>

#include <random>

#include "eval/shapes.h"
#include "spa/core/error.h"
#include "spa/render/renderer.h"

using namespace spa;
using namespace spa::render;

namespace {

// Reference silhouette: every face's corners projected by the test's own camera formulas and
// rasterised with edge functions at pixel centres (independent of Embree and Camera::project).
std::vector<uint8_t> rasterise_silhouette(const Mesh& m, const Camera& cam) {
  const int W = cam.width, H = cam.height;
  const float aspect = float(W) / H;
  std::vector<Eigen::Vector2f> p(m.num_vertices());
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    const Eigen::Vector3f d = Eigen::Vector3f(m.vertices.row(v)) - cam.eye;
    float x = d.dot(cam.right), y = d.dot(cam.up);
    if (cam.orthographic()) {
      x /= cam.ortho_half_height * aspect, y /= cam.ortho_half_height;
    } else {
      const float z = d.dot(cam.forward);
      x /= z * cam.tan_half_fov_y * aspect, y /= z * cam.tan_half_fov_y;
    }
    p[v] = {(x + 1) * 0.5f * W, (1 - y) * 0.5f * H};
  }
  std::vector<uint8_t> mask(size_t(W) * H, 0);
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector2f a = p[m.faces(f, 0)], b = p[m.faces(f, 1)], c = p[m.faces(f, 2)];
    const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()})))),
              x1 = std::min(W - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()})))),
              y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()})))),
              y1 = std::min(H - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    auto edge = [](const Eigen::Vector2f& u, const Eigen::Vector2f& v, const Eigen::Vector2f& q) {
      return (v.x() - u.x()) * (q.y() - u.y()) - (v.y() - u.y()) * (q.x() - u.x());
    };
    const float area = edge(a, b, c);
    if (area == 0) continue;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2f q(x + 0.5f, y + 0.5f);
        const float e0 = edge(a, b, q) / area, e1 = edge(b, c, q) / area, e2 = edge(c, a, q) / area;
        if (e0 >= 0 && e1 >= 0 && e2 >= 0) mask[size_t(y) * W + x] = 1;
      }
  }
  return mask;
}

double mask_iou(const Image& rgba, const std::vector<uint8_t>& ref, int64_t* covered = nullptr) {
  int64_t inter = 0, uni = 0, cov = 0;
  for (int y = 0; y < rgba.height; ++y)
    for (int x = 0; x < rgba.width; ++x) {
      const bool a = rgba.at(x, y)[3] > 127, b = ref[size_t(y) * rgba.width + x];
      inter += a && b, uni += a || b, cov += a;
    }
  if (covered) *covered = cov;
  return uni ? double(inter) / uni : 0;
}

int64_t count_non_background(const Image& img, const Rgb& bg) {
  int64_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.at(x, y);
      n += p[0] != bg[0] || p[1] != bg[1] || p[2] != bg[2];
    }
  return n;
}

}  // namespace

TEST(Render, SilhouetteMatchesProjectionOrthographicAndPerspective) {
  Mesh torus = test::make_torus(0.5f, 0.15f);
  for (float fov : {0.0f, 35.0f}) {
    RenderOptions o;
    o.width = 160, o.height = 120, o.supersample = 1, o.alpha = true, o.color = "grey";
    o.yaw_deg = 25, o.pitch_deg = 40, o.fov_deg = fov;
    const Image img = render_mesh(torus, o);
    ASSERT_EQ(img.channels, 4);
    Eigen::AlignedBox3f box;
    for (int64_t v = 0; v < torus.num_vertices(); ++v) box.extend(Eigen::Vector3f(torus.vertices.row(v)));
    const Camera cam = render_camera(box, o);
    int64_t covered = 0;
    const double iou = mask_iou(img, rasterise_silhouette(torus, cam), &covered);
    EXPECT_GT(iou, 0.98) << "fov " << fov;
    EXPECT_GT(covered, 160 * 120 / 8) << "the object should fill a good part of the frame";
  }
}

TEST(Render, VertexColoursAndShading) {
  Mesh s = test::make_sphere(0.5f, Eigen::Vector3f::Zero(), 24, 48);
  s.colors = MatX3u8::Zero(s.num_vertices(), 3);
  s.colors.col(0).setConstant(220);  // red
  RenderOptions o;
  o.width = o.height = 64;
  const Image img = render_mesh(s, o);
  ASSERT_EQ(img.channels, 3);
  EXPECT_GT(count_non_background(img, o.background), 64 * 64 / 3);
  const uint8_t* c = img.at(32, 32);
  EXPECT_GT(c[0], 150);
  EXPECT_LT(c[1], 30);
  // The centre faces the headlight, a pixel near the limb does not: shading is not flat.
  const uint8_t* rim = img.at(32, 8);
  EXPECT_GT(c[0], rim[0] + 20);
}

TEST(Render, NormalsFacingTheCameraAreBlue) {
  const Mesh s = test::make_sphere(0.5f, Eigen::Vector3f::Zero(), 24, 48);
  RenderOptions o;
  o.width = o.height = 64, o.color = "normals";
  const Image img = render_mesh(s, o);
  const uint8_t* c = img.at(32, 32);  // normal ~ (0, 0, 1) at yaw 0 -> (128, 128, 255)
  EXPECT_NEAR(c[0], 128, 12);
  EXPECT_NEAR(c[1], 128, 12);
  EXPECT_GT(c[2], 245);
}

TEST(Render, LabelColoursAreDistinct) {
  for (int a = 0; a < 8; ++a)
    for (int b = a + 1; b < 8; ++b) {
      const Rgb ca = label_color(a), cb = label_color(b);
      const int d = std::abs(ca[0] - cb[0]) + std::abs(ca[1] - cb[1]) + std::abs(ca[2] - cb[2]);
      EXPECT_GT(d, 60) << a << " vs " << b;
    }
  EXPECT_EQ(label_color(9), label_color(1));
  // Left half label 0, right half label 3: both colours appear, on the right sides.
  Mesh s = test::make_sphere(0.5f, Eigen::Vector3f::Zero(), 24, 48);
  s.labels.resize(s.num_vertices());
  for (int64_t v = 0; v < s.num_vertices(); ++v) s.labels[v] = s.vertices(v, 0) < 0 ? 0 : 3;
  RenderOptions o;
  o.width = o.height = 64, o.color = "labels", o.ambient = 1;  // unshaded: exact palette colours
  const Image img = render_mesh(s, o);
  const uint8_t *l = img.at(20, 32), *r = img.at(44, 32);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(l[c], label_color(0)[c], 2);
    EXPECT_NEAR(r[c], label_color(3)[c], 2);
  }
  Mesh unlabelled = test::make_sphere(0.5f);
  EXPECT_THROW(render_mesh(unlabelled, o), Error);
}

TEST(Render, TextureIsSampledByUv) {
  // A quad facing the camera, texture left half red, right half blue.
  Mesh q;
  q.vertices.resize(4, 3);
  q.vertices << -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0;
  q.faces.resize(2, 3);
  q.faces << 0, 1, 2, 0, 2, 3;
  q.uvs.resize(4, 2);
  q.uvs << 0, 0, 1, 0, 1, 1, 0, 1;
  q.texture = Image(8, 8, 3);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      uint8_t* p = q.texture.at(x, y);
      p[0] = x < 4 ? 255 : 0, p[2] = x < 4 ? 0 : 255;
    }
  RenderOptions o;
  o.width = o.height = 64, o.ambient = 1;
  const Image img = render_mesh(q, o);  // "vertex" falls back to the texture without colours
  EXPECT_GT(img.at(12, 32)[0], 240);
  EXPECT_LT(img.at(12, 32)[2], 15);
  EXPECT_GT(img.at(52, 32)[2], 240);
  EXPECT_LT(img.at(52, 32)[0], 15);
}

TEST(Render, PointCloudRendersAsADisc) {
  std::mt19937 rng(1);
  std::normal_distribution<float> g;
  Mesh pts;
  pts.vertices.resize(4000, 3);
  pts.normals.resize(4000, 3);
  pts.labels.resize(4000);
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3f n = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
    pts.vertices.row(i) = 0.5f * n;
    pts.normals.row(i) = n;
    pts.labels[i] = i % 8;
  }
  RenderOptions o;
  o.width = o.height = 96, o.alpha = true, o.fov_deg = 0, o.color = "labels";
  const Image img = render_points(pts, o);
  // Coverage close to the projected disc (radius 0.5 plus the sphere radius) inside the frame.
  Eigen::AlignedBox3f box(Eigen::Vector3f::Constant(-0.5f), Eigen::Vector3f::Constant(0.5f));
  int64_t covered = 0, inside_disc = 0, disc = 0;
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x) {
      const bool a = img.at(x, y)[3] > 127;
      const bool in = std::hypot(x + 0.5 - 48, y + 0.5 - 48) < 0.9 * 48 / o.margin;
      covered += a, disc += in, inside_disc += a && in;
    }
  EXPECT_GT(double(inside_disc) / disc, 0.97);
  EXPECT_GT(covered, 0);
  o.color = "vertex";  // no colours: grey
  EXPECT_GT(count_non_background(render_points(pts, o), {0, 0, 0}), 100);
  Mesh none;
  EXPECT_THROW(render_points(none, o), Error);
}

TEST(Render, TurntableContactSheetAndSideBySide) {
  const Mesh s = test::make_box({0, 0, 0}, {1, 2, 0.5f});
  RenderOptions o;
  o.width = 40, o.height = 50;
  const Image sheet = render_turntable(s, 6, 3, o);
  EXPECT_EQ(sheet.width, 120);
  EXPECT_EQ(sheet.height, 100);
  EXPECT_GT(count_non_background(sheet, o.background), 6 * 200);

  Image a(30, 20, 3, 0), b(10, 40, 1, 128);
  const Image cs = contact_sheet({a, b, a}, 2);
  EXPECT_EQ(cs.width, 60);
  EXPECT_EQ(cs.height, 80);
  EXPECT_EQ(cs.channels, 3);
  EXPECT_EQ(cs.at(35, 10)[0], 255);  // cell 1 around the narrow grey image is background
  EXPECT_EQ(cs.at(45, 10)[1], 128);

  const Image sbs = side_by_side({a, a}, {"prediction", "ground truth"});
  EXPECT_EQ(sbs.width, 60);
  EXPECT_GT(sbs.height, 20);
  int dark_in_band = 0;
  for (int y = 0; y < sbs.height - 20; ++y)
    for (int x = 0; x < sbs.width; ++x) dark_in_band += sbs.at(x, y)[0] < 100;
  EXPECT_GT(dark_in_band, 10) << "captions are drawn";
  EXPECT_THROW(side_by_side({a, a}, {"one"}), Error);
}

TEST(Render, BadOptionsGiveClearErrors) {
  const Mesh s = test::make_sphere(0.5f, Eigen::Vector3f::Zero(), 8, 16);
  RenderOptions o;
  o.color = "rainbow";
  try {
    render_mesh(s, o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("valid: vertex, texture, labels, normals, grey"), std::string::npos) << e.what();
  }
  o.color = "vertex";
  o.width = 0;
  EXPECT_THROW(render_mesh(s, o), Error);
}
