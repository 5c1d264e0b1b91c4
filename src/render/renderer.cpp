#include "spa/render/renderer.h"

#include <ATen/Parallel.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "spa/geometry/embree_scene.h"
#include "spa/geometry/surface_distance.h"
#include "spa/render/text.h"

namespace spa::render {

namespace {

enum class ColorMode { Vertex, Texture, Labels, Normals, Grey };

ColorMode parse_mode(const std::string& name) {
  if (name == "vertex") return ColorMode::Vertex;
  if (name == "texture") return ColorMode::Texture;
  if (name == "labels") return ColorMode::Labels;
  if (name == "normals") return ColorMode::Normals;
  if (name == "grey") return ColorMode::Grey;
  SPA_THROW("render: unknown colour mode '{}' (valid: {})", name, fmt::join(color_modes(), ", "));
}

Eigen::Vector3f rgb01(const Rgb& c) { return Eigen::Vector3f(c[0], c[1], c[2]) / 255.0f; }
const Eigen::Vector3f kGrey(0.78f, 0.78f, 0.78f);

// Bilinear lookup with wrap-around; v = 0 is the bottom row (OBJ / glTF-from-OBJ convention).
Eigen::Vector3f sample_texture(const Image& t, float u, float v) {
  if (t.empty()) return kGrey;
  u -= std::floor(u);
  v -= std::floor(v);
  const float x = u * t.width - 0.5f, y = (1 - v) * t.height - 0.5f;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = x - x0, fy = y - y0;
  auto px = [&](int xi, int yi) {
    xi = ((xi % t.width) + t.width) % t.width;
    yi = std::clamp(yi, 0, t.height - 1);
    const uint8_t* p = t.at(xi, yi);
    if (t.channels >= 3) return Eigen::Vector3f(Eigen::Vector3f(p[0], p[1], p[2]) / 255.0f);
    return Eigen::Vector3f(Eigen::Vector3f::Constant(p[0] / 255.0f));
  };
  return (1 - fy) * ((1 - fx) * px(x0, y0) + fx * px(x0 + 1, y0)) + fy * ((1 - fx) * px(x0, y0 + 1) + fx * px(x0 + 1, y0 + 1));
}

// Ambient + a headlight (from the eye) + a key light from the upper left of the camera.
float lambert(const Eigen::Vector3f& n, const Eigen::Vector3f& dir, const Camera& cam, float ambient) {
  const Eigen::Vector3f key = (-cam.forward + 0.6f * cam.up - 0.4f * cam.right).normalized();
  const float head = std::max(0.0f, -n.dot(dir)), k = std::max(0.0f, n.dot(key));
  return ambient + (1 - ambient) * std::min(1.0f, 0.75f * head + 0.35f * k);
}

// Casts supersample^2 rays per pixel; shade(rayhit, dir) returns the colour (0..1) of a hit.
template <class Shade>
Image trace(RTCScene scene, const Camera& cam, const RenderOptions& o, const Shade& shade) {
  const int W = o.width, H = o.height, S = o.supersample, C = o.alpha ? 4 : 3;
  Image img(W, H, C);
  const Eigen::Vector3f bg = rgb01(o.background);
  at::parallel_for(0, H, 1, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        int hits = 0;
        for (int sy = 0; sy < S; ++sy)
          for (int sx = 0; sx < S; ++sx) {
            Eigen::Vector3f org, dir;
            cam.ray(x + (sx + 0.5f) / S, static_cast<float>(y) + (sy + 0.5f) / S, &org, &dir);
            RTCRayHit rh;
            if (!geometry::intersect1(scene, org, dir, 0, &rh)) continue;
            sum += shade(rh, dir).cwiseMax(0.0f).cwiseMin(1.0f);
            ++hits;
          }
        const float cov = static_cast<float>(hits) / (S * S);
        const Eigen::Vector3f mean = hits ? Eigen::Vector3f(sum / hits) : bg;
        // RGBA keeps the unblended colour (alpha carries the coverage); RGB blends over the background.
        const Eigen::Vector3f out = o.alpha ? mean : Eigen::Vector3f(cov * mean + (1 - cov) * bg);
        uint8_t* p = img.at(x, static_cast<int>(y));
        for (int c = 0; c < 3; ++c) p[c] = static_cast<uint8_t>(std::lround(out[c] * 255));
        if (o.alpha) p[3] = static_cast<uint8_t>(std::lround(cov * 255));
      }
  });
  return img;
}

void check_options(const RenderOptions& o) {
  SPA_CHECK(o.width > 0 && o.height > 0 && o.width <= 16384 && o.height <= 16384,
            "render: image size must be in 1..16384, got {}x{}", o.width, o.height);
  SPA_CHECK(o.supersample >= 1 && o.supersample <= 8, "render: supersample must be in 1..8, got {}", o.supersample);
  SPA_CHECK(o.ambient >= 0 && o.ambient <= 1, "render: ambient must be in [0, 1], got {}", o.ambient);
}

Eigen::Vector3f label_rgb(const VecXi& labels, int64_t i) { return rgb01(label_color(labels[i])); }
Eigen::Vector3f vertex_rgb(const MatX3u8& colors, int64_t i) {
  return Eigen::Vector3f(colors(i, 0), colors(i, 1), colors(i, 2)) / 255.0f;
}

}  // namespace

const std::vector<std::string>& color_modes() {
  static const std::vector<std::string> modes = {"vertex", "texture", "labels", "normals", "grey"};
  return modes;
}

Rgb label_color(int label) {
  // Tableau-like qualitative palette: distinguishable at a glance, also in grey-ish lighting.
  static const Rgb palette[8] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},  {214, 39, 40},
                                 {148, 103, 189}, {140, 86, 75},  {227, 119, 194}, {188, 189, 34}};
  if (label < 0) return {128, 128, 128};
  return palette[label % 8];
}

Camera render_camera(const Eigen::AlignedBox3f& box, const RenderOptions& o) {
  CameraOptions c;
  c.width = o.width, c.height = o.height, c.yaw_deg = o.yaw_deg, c.pitch_deg = o.pitch_deg, c.fov_deg = o.fov_deg,
  c.margin = o.margin;
  return frame_camera(box, c);
}

Image render_mesh(const Mesh& mesh, const RenderOptions& o) {
  check_options(o);
  validate_mesh(mesh, "render_mesh");
  SPA_CHECK(mesh.num_faces() > 0, "render_mesh: the mesh has no faces (use render_points for point clouds)");
  ColorMode mode = parse_mode(o.color);
  SPA_CHECK(mode != ColorMode::Labels || mesh.has_labels(),
            "render_mesh: colour mode 'labels' needs per-vertex labels, but the mesh has {} labels for {} vertices",
            mesh.labels.rows(), mesh.num_vertices());
  const bool has_tex = mesh.has_uvs() && !mesh.texture.empty();
  SPA_CHECK(mode != ColorMode::Texture || has_tex, "render_mesh: colour mode 'texture' needs uvs and a texture image");
  if (mode == ColorMode::Vertex && !mesh.has_colors()) mode = has_tex ? ColorMode::Texture : ColorMode::Grey;
  const MatX3i& UF = mesh.face_uvs.rows() ? mesh.face_uvs : mesh.faces;
  if (mode == ColorMode::Texture) {
    const int64_t T = mesh.uvs.rows();
    SPA_CHECK(UF.rows() == mesh.num_faces(), "render_mesh: face_uvs has {} rows, expected {} (one per face)", UF.rows(),
              mesh.num_faces());
    SPA_CHECK(UF.minCoeff() >= 0 && UF.maxCoeff() < T, "render_mesh: uv indices out of range (uvs has {} rows)", T);
  }
  const MatX3f N = mesh.has_normals() ? mesh.normals : per_vertex_normals(mesh.vertices, mesh.faces);
  const geometry::EmbreeScene scene = geometry::EmbreeScene::triangles(mesh.vertices, mesh.faces);
  const Eigen::AlignedBox3f box = o.frame_box.isEmpty() ? geometry::vertex_box(mesh.vertices) : o.frame_box;
  const Camera cam = render_camera(box, o);
  const MatX3i& F = mesh.faces;
  return trace(scene.scene(), cam, o, [&](const RTCRayHit& rh, const Eigen::Vector3f& dir) -> Eigen::Vector3f {
    const int64_t f = rh.hit.primID;
    const float w[3] = {1 - rh.hit.u - rh.hit.v, rh.hit.u, rh.hit.v};
    Eigen::Vector3f n = w[0] * N.row(F(f, 0)) + w[1] * N.row(F(f, 1)) + w[2] * N.row(F(f, 2));
    if (n.squaredNorm() < 1e-12f) n = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    n.normalize();
    if (n.dot(dir) > 0) n = -n;  // two-sided: light the side that faces the camera
    switch (mode) {
      case ColorMode::Normals:
        return (n * 0.5f).array() + 0.5f;
      case ColorMode::Labels: {
        // The label of the nearest corner: labels are categorical, blending them means nothing.
        const int k = static_cast<int>(std::max_element(w, w + 3) - w);
        return label_rgb(mesh.labels, F(f, k)) * lambert(n, dir, cam, o.ambient);
      }
      case ColorMode::Vertex: {
        const Eigen::Vector3f c = w[0] * vertex_rgb(mesh.colors, F(f, 0)) + w[1] * vertex_rgb(mesh.colors, F(f, 1)) +
                                  w[2] * vertex_rgb(mesh.colors, F(f, 2));
        return c * lambert(n, dir, cam, o.ambient);
      }
      case ColorMode::Texture: {
        const Eigen::Vector2f uv =
            w[0] * mesh.uvs.row(UF(f, 0)) + w[1] * mesh.uvs.row(UF(f, 1)) + w[2] * mesh.uvs.row(UF(f, 2));
        return sample_texture(mesh.texture, uv.x(), uv.y()) * lambert(n, dir, cam, o.ambient);
      }
      case ColorMode::Grey:
        break;
    }
    return kGrey * lambert(n, dir, cam, o.ambient);
  });
}

Image render_points(const Mesh& points, const RenderOptions& o) {
  check_options(o);
  const int64_t P = points.num_vertices();
  SPA_CHECK(P > 0, "render_points: the point cloud is empty");
  Mesh cloud = points;
  cloud.faces.resize(0, 3);
  cloud.face_uvs.resize(0, 3);
  validate_mesh(cloud, "render_points");
  ColorMode mode = parse_mode(o.color);
  SPA_CHECK(mode != ColorMode::Texture, "render_points: colour mode 'texture' needs a mesh (use vertex colours)");
  SPA_CHECK(mode != ColorMode::Labels || cloud.has_labels(),
            "render_points: colour mode 'labels' needs per-point labels, but there are {} labels for {} points",
            cloud.labels.rows(), P);
  if (mode == ColorMode::Vertex && !cloud.has_colors()) mode = ColorMode::Grey;
  Eigen::AlignedBox3f box = geometry::vertex_box(cloud.vertices);
  float r = o.point_radius;
  if (r <= 0) {
    // Spheres about as wide as the mean spacing of N points spread over a surface of roughly
    // the box's area, so a surface sample renders closed without blurring detail.
    const Eigen::Vector3f e = box.sizes();
    const float area = 0.6f * 2 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
    r = 1.2f * std::sqrt(area / (float(M_PI) * P));
    if (!(r > 0)) r = std::max(1e-3f, 0.01f * e.norm());
  }
  box.extend(box.min() - Eigen::Vector3f::Constant(r));
  box.extend(box.max() + Eigen::Vector3f::Constant(r));
  if (!o.frame_box.isEmpty()) box = o.frame_box;
  const geometry::EmbreeScene scene = geometry::EmbreeScene::spheres(cloud.vertices, r);
  const Camera cam = render_camera(box, o);
  const bool point_normals = cloud.has_normals();
  return trace(scene.scene(), cam, o, [&](const RTCRayHit& rh, const Eigen::Vector3f& dir) -> Eigen::Vector3f {
    const int64_t i = rh.hit.primID;
    Eigen::Vector3f n = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
    if (point_normals && cloud.normals.row(i).squaredNorm() > 1e-12f) {
      n = cloud.normals.row(i).normalized();
      if (n.dot(dir) > 0) n = -n;
    }
    switch (mode) {
      case ColorMode::Normals:
        return (n * 0.5f).array() + 0.5f;
      case ColorMode::Labels:
        return label_rgb(cloud.labels, i) * lambert(n, dir, cam, o.ambient);
      case ColorMode::Vertex:
        return vertex_rgb(cloud.colors, i) * lambert(n, dir, cam, o.ambient);
      default:
        break;
    }
    return kGrey * lambert(n, dir, cam, o.ambient);
  });
}

Image render_turntable(const Mesh& m, int n, int columns, const RenderOptions& o) {
  SPA_CHECK(n >= 1, "render_turntable: need at least one view, got {}", n);
  SPA_CHECK(m.num_vertices() > 0, "render_turntable: the mesh is empty");
  // The box swept by the object turning about the vertical axis through its centre: every view
  // gets the same scale, so the sheet reads as one object turning.
  RenderOptions view = o;
  if (view.frame_box.isEmpty()) {
    const Eigen::AlignedBox3f b = geometry::vertex_box(m.vertices);
    const Eigen::Vector3f c = b.center();
    float rad = 0;
    for (int64_t i = 0; i < m.num_vertices(); ++i)
      rad = std::max(rad, std::hypot(m.vertices(i, 0) - c.x(), m.vertices(i, 2) - c.z()));
    view.frame_box = Eigen::AlignedBox3f(Eigen::Vector3f(c.x() - rad, b.min().y(), c.z() - rad),
                                         Eigen::Vector3f(c.x() + rad, b.max().y(), c.z() + rad));
  }
  std::vector<Image> views;
  for (int i = 0; i < n; ++i) {
    view.yaw_deg = o.yaw_deg + 360.0f * i / n;
    views.push_back(m.num_faces() > 0 ? render_mesh(m, view) : render_points(m, view));
  }
  return contact_sheet(views, columns, o.background);
}

namespace {
// Copies `src` into `dst` at (x0, y0), converting channels (grey -> RGB, RGB -> RGBA opaque).
void blit(const Image& src, Image& dst, int x0, int y0) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const int dx = x0 + x, dy = y0 + y;
      if (dx < 0 || dy < 0 || dx >= dst.width || dy >= dst.height) continue;
      const uint8_t* s = src.at(x, y);
      uint8_t* d = dst.at(dx, dy);
      for (int c = 0; c < dst.channels; ++c) {
        if (c < 3)
          d[c] = src.channels >= 3 ? s[std::min(c, 2)] : s[0];
        else
          d[c] = src.channels == 4 ? s[3] : (src.channels == 2 ? s[1] : 255);
      }
    }
}

Image blank(int w, int h, int channels, const Rgb& bg) {
  Image img(w, h, channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.at(x, y);
      for (int c = 0; c < channels; ++c) p[c] = c < 3 ? bg[c] : 0;
    }
  return img;
}
}  // namespace

Image contact_sheet(const std::vector<Image>& images, int columns, Rgb background) {
  SPA_CHECK(!images.empty(), "contact_sheet: no images");
  SPA_CHECK(columns >= 1, "contact_sheet: columns must be >= 1, got {}", columns);
  int cw = 0, ch = 0, channels = 3;
  for (size_t i = 0; i < images.size(); ++i) {
    SPA_CHECK(!images[i].empty(), "contact_sheet: image {} is empty", i);
    cw = std::max(cw, images[i].width);
    ch = std::max(ch, images[i].height);
    channels = std::max(channels, images[i].channels == 4 ? 4 : 3);
  }
  const int cols = std::min<int>(columns, static_cast<int>(images.size()));
  const int rows = static_cast<int>((images.size() + cols - 1) / cols);
  Image sheet = blank(cw * cols, ch * rows, channels, background);
  for (size_t i = 0; i < images.size(); ++i) {
    const int cx = static_cast<int>(i % cols) * cw, cy = static_cast<int>(i / cols) * ch;
    blit(images[i], sheet, cx + (cw - images[i].width) / 2, cy + (ch - images[i].height) / 2);
  }
  return sheet;
}

Image side_by_side(const std::vector<Image>& images, const std::vector<std::string>& captions, Rgb background) {
  SPA_CHECK(!images.empty(), "side_by_side: no images");
  SPA_CHECK(captions.empty() || captions.size() == images.size(),
            "side_by_side: {} captions for {} images (give one per image or none)", captions.size(), images.size());
  int w = 0, h = 0, channels = 3;
  for (size_t i = 0; i < images.size(); ++i) {
    SPA_CHECK(!images[i].empty(), "side_by_side: image {} is empty", i);
    w += images[i].width;
    h = std::max(h, images[i].height);
    channels = std::max(channels, images[i].channels == 4 ? 4 : 3);
  }
  const int scale = std::max(1, h / 256);
  const int band = captions.empty() ? 0 : text_height("Ag", scale) + 8 * scale;
  Image out = blank(w, h + band, channels, background);
  int x = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    blit(images[i], out, x, band + (h - images[i].height) / 2);
    if (!captions.empty()) {
      const int tw = text_width(captions[i], scale);
      draw_text(out, x + (images[i].width - tw) / 2, 4 * scale, captions[i], {0, 0, 0}, scale);
    }
    x += images[i].width;
  }
  return out;
}

}  // namespace spa::render
