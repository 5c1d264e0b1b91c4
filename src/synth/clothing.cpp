#include "clothing.h"

#include <Eigen/LU>
#include <cmath>
#include <cstring>

#include "spa/geometry/knn.h"
#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/core/rng.h"

namespace spa::synth::detail {

namespace {

constexpr float kPi = 3.14159265358979f;
// Fold drivers (pose_clothed): left / right sleeve, left / right trouser leg, torso, skirt.
enum Driver { SleeveL = 0, SleeveR, LegL, LegR, Torso, kNumDrivers };

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

MatXf to_matxf(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
  MatXf m(c.size(0), c.size(1));
  std::memcpy(m.data(), c.data_ptr<float>(), sizeof(float) * static_cast<size_t>(c.numel()));
  return m;
}

// [55,12]: the top 3 rows of every A_j, row-major, so that [V,55] x [55,12] gives each vertex's
// blended 3x4 transform.
MatXf flat_transforms(const torch::Tensor& A) {
  return to_matxf(A.reshape({-1, 4, 4}).slice(1, 0, 3).reshape({-1, 12}));
}

Eigen::Vector3f rgb(int r, int g, int b) { return Eigen::Vector3f(r, g, b) / 255.0f; }

// Circular moving average of a closed ring of values.
std::vector<float> smooth_ring(const std::vector<float>& v, int half) {
  const int n = static_cast<int>(v.size());
  std::vector<float> out(v.size());
  for (int i = 0; i < n; ++i) {
    float s = 0;
    for (int k = -half; k <= half; ++k) s += v[static_cast<size_t>(((i + k) % n + n) % n)];
    out[static_cast<size_t>(i)] = s / (2 * half + 1);
  }
  return out;
}

}  // namespace

const char* material_name(int m) {
  static const char* names[kNumMaterials] = {"skin", "shirt", "trousers", "skirt", "hair", "shoes", "eye", "lips"};
  SPA_CHECK(m >= 0 && m < kNumMaterials, "material {} out of range", m);
  return names[m];
}

Eigen::Vector3f ClothedTemplate::color_at(int m, const Eigen::Vector3f& p) const {
  const Eigen::Vector3f* pal = palette[m];
  const Eigen::Vector3f chest = rest_joints.row(9).transpose(), head = rest_joints.row(15).transpose();
  switch (m) {
    case Shirt: {
      // Horizontal stripes, and a logo-like patch (disc with a ring and a bar) on the left chest.
      const Eigen::Vector2f logo(chest.x() + 0.07f, chest.y() + 0.01f);
      const float d = (Eigen::Vector2f(p.x(), p.y()) - logo).norm();
      if (p.z() > chest.z() + 0.02f && d < 0.045f) {
        if (d < 0.03f && std::abs(p.y() - logo.y()) < 0.008f) return pal[0];
        return d > 0.036f ? pal[0] : pal[2];
      }
      const float s = p.y() / 0.04f - std::floor(p.y() / 0.04f);
      return s < 0.3f ? pal[1] : pal[0];
    }
    case Trousers: {
      const int cx = static_cast<int>(std::floor((p.x() + p.z()) / 0.03f)), cy = static_cast<int>(std::floor(p.y() / 0.03f));
      const bool line = std::abs(p.x() + p.z() - 0.03f * std::round((p.x() + p.z()) / 0.03f)) < 0.002f;
      return line ? pal[2] : (((cx + cy) & 1) ? pal[0] : pal[1]);
    }
    case Skirt: {
      const float a = std::atan2(p.x(), p.z() - skirt_center_z);
      const float u = a * 8 / kPi, v = p.y() / 0.05f;
      const bool band_u = u - std::floor(u) < 0.25f, band_v = v - std::floor(v) < 0.25f;
      return band_u && band_v ? pal[2] : (band_u || band_v ? pal[1] : pal[0]);
    }
    case Hair: {
      const float a = std::atan2(p.x() - head.x(), p.z() - head.z());
      const float streak = 0.5f + 0.5f * std::sin(a * 70 + 20 * p.y());
      return pal[0] * (1 - 0.35f * streak) + pal[1] * 0.35f * streak;
    }
    case Shoes:
      return p.y() < skin_floor_y + 0.015f ? pal[1] : pal[0];
    case Eye: {
      // Iris and pupil around the front-most point of each eyeball.
      const int j = p.x() > head.x() ? 23 : 24;
      const Eigen::Vector3f c = rest_joints.row(j).transpose();
      const Eigen::Vector3f d = p - c;
      const float off = std::hypot(d.x(), d.y());
      if (d.z() > 0 && off < 0.0035f) return pal[2];
      if (d.z() > 0 && off < 0.0065f) return pal[1];
      return pal[0];
    }
    case Lips:
      return pal[0];
    default: {
      // Skin with a faint large-scale variation so that it is not one flat colour.
      const float n = 0.03f * std::sin(7 * p.x() + 3 * p.y()) * std::sin(5 * p.z() + 2 * p.y());
      return (pal[0] * (1 + n)).cwiseMin(1.0f);
    }
  }
}

ClothedTemplate build_clothed_template(const body::SmplxModel& model, const torch::Tensor& betas,
                                       const std::vector<int>& mouth_vertices, const ClothingOptions& o) {
  SPA_CHECK(o.outfit == "trousers" || o.outfit == "dress" || o.outfit == "none",
            "clothing: unknown outfit '{}' (expected trousers, dress or none)", o.outfit);
  torch::NoGradGuard no_grad;
  ClothedTemplate t;
  t.options = o;
  body::SmplxParams rest_params = body::SmplxParams::zeros(1, betas.size(1), model.num_expression());
  rest_params.betas = betas.to(torch::kFloat).reshape({1, -1});
  const body::SmplxOutput rest_out = model.forward(rest_params);
  const MatX3f v_shaped = to_matx3f(rest_out.v_shaped[0]);
  t.rest_joints = to_matx3f(rest_out.rest_joints[0]);
  const MatXf W0 = to_matxf(model.lbs_weights());
  const MatX3i F0 = to_matx3i(model.faces());

  const bool dress = o.outfit == "dress", clothed = o.outfit != "none";
  const int ring_segments = 96, rings = 16;
  const int64_t skirt_faces = dress ? static_cast<int64_t>(ring_segments) * (rings - 1) * 4 + 2 * ring_segments : 0;
  t.refined = refine_longest_edges(v_shaped, F0, o.target_faces > 0 ? o.target_faces - skirt_faces : 0);
  const Refined& R = t.refined;
  const int64_t nb = R.num_vertices();
  t.num_body = nb;
  MatX3f body_rest = R.apply(v_shaped);
  MatXf body_w = R.apply(W0);
  for (int64_t v = 0; v < nb; ++v) body_w.row(v) /= body_w.row(v).sum();
  t.body_normals = per_vertex_normals(body_rest, R.faces);
  const std::vector<int> body_parts = body::vertex_parts_from_weights(body_w);

  // Landmarks (docs/METHOD.md section 12 joint order).
  const auto J = [&](int j) { return Eigen::Vector3f(t.rest_joints.row(j).transpose()); };
  const float y_waist = J(3).y(), y_neck = J(12).y(), y_ankle = std::min(J(7).y(), J(8).y());
  const float elbow_x = 0.5f * (std::abs(J(18).x()) + std::abs(J(19).x()));
  const float shoulder_x = 0.5f * (std::abs(J(16).x()) + std::abs(J(17).x()));
  float head_top = -1e9f;
  t.skin_floor_y = 1e9f;
  for (int64_t v = 0; v < nb; ++v) {
    if (body_parts[static_cast<size_t>(v)] == 0) head_top = std::max(head_top, body_rest(v, 1));
    t.skin_floor_y = std::min(t.skin_floor_y, body_rest(v, 1));
  }
  const float hairline = J(15).y() + 0.62f * (head_top - J(15).y());
  std::vector<char> mouth(static_cast<size_t>(model.num_vertices()), 0);
  for (int v : mouth_vertices) mouth[static_cast<size_t>(v)] = 1;

  // Materials and raw thickness of the refined body.
  std::vector<uint8_t> mat(static_cast<size_t>(nb), Skin);
  VecXf thick = VecXf::Zero(nb);
  t.fold_driver.assign(static_cast<size_t>(nb), -1);
  t.fold_coord = VecXf::Zero(nb);
  for (int64_t v = 0; v < nb; ++v) {
    const Eigen::Vector3f p = body_rest.row(v).transpose();
    const int part = body_parts[static_cast<size_t>(v)];
    const float eye_w = body_w(v, 23) + body_w(v, 24);
    int src = R.stencil[static_cast<size_t>(v)][0].first;  // dominant model vertex
    uint8_t m = Skin;
    float th = 0;
    int drv = -1;
    if (eye_w > 0.5f) {
      m = Eye;
    } else if (mouth[static_cast<size_t>(src)]) {
      m = Lips;
    } else if (clothed) {
      const bool torso = part == 1 && p.y() < y_neck - 0.03f;
      const bool sleeve = (part == 2 || part == 3) && std::abs(p.x()) < elbow_x - 0.04f;
      const bool leg_zone = part == 1 || part == 6 || part == 7;
      if ((part == 6 || part == 7) && p.y() < y_ankle + 0.035f) {
        m = Shoes, th = 0.012f;
      } else if ((torso && p.y() >= y_waist - 0.05f) || sleeve || (dress && torso)) {
        m = Shirt;
        th = sleeve ? 0.010f : 0.013f;
        drv = sleeve ? (part == 2 ? SleeveL : SleeveR) : Torso;
        t.fold_coord[v] = sleeve ? std::abs(p.x()) - shoulder_x : p.y();
      } else if (!dress && leg_zone && p.y() < y_waist && p.y() > y_ankle + 0.08f) {
        m = Trousers, th = 0.010f;
        drv = p.x() > 0 ? LegL : LegR;
        t.fold_coord[v] = p.y();
      } else if (dress && part == 0 &&
                 (p.y() > hairline || (p.z() < J(15).z() - 0.005f && p.y() > y_neck + 0.03f))) {
        m = Hair;
        th = 0.012f + 0.012f * smoothstep(hairline, head_top, p.y());
      }
    }
    mat[static_cast<size_t>(v)] = m;
    thick[v] = th;
    t.fold_driver[static_cast<size_t>(v)] = drv;
  }
  // Smooth the thickness so hems are steep but not cliffs (a few rings of the refined mesh).
  std::vector<std::vector<int>> nbrs(static_cast<size_t>(nb));
  for (int64_t f = 0; f < R.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) nbrs[static_cast<size_t>(R.faces(f, k))].push_back(R.faces(f, (k + 1) % 3));
  for (int it = 0; it < 3; ++it) {
    VecXf next = thick;
    for (int64_t v = 0; v < nb; ++v) {
      const auto& nv = nbrs[static_cast<size_t>(v)];
      if (nv.empty()) continue;
      float s = 0;
      for (int u : nv) s += thick[u];
      next[v] = 0.5f * thick[v] + 0.5f * s / static_cast<float>(nv.size());
    }
    thick = next;
  }
  t.fold_mask = VecXf::Zero(nb);
  for (int64_t v = 0; v < nb; ++v) {
    const int part = body_parts[static_cast<size_t>(v)];
    if (part == 4 || part == 5 || mat[static_cast<size_t>(v)] == Eye || mat[static_cast<size_t>(v)] == Lips) thick[v] = 0;
    t.fold_mask[v] = t.fold_driver[static_cast<size_t>(v)] >= 0 ? std::clamp(thick[v] / 0.010f, 0.0f, 1.0f) : 0.0f;
  }
  t.thickness = thick;

  // The skirt: a flared double-walled shell from just below the waist to above the knees.
  MatX3f skirt;
  MatXf skirt_w;
  std::vector<std::array<int, 3>> skirt_f;
  if (dress) {
    const float z_c = J(0).z(), y_top = y_waist - 0.01f;
    const float y_hem = 0.5f * (J(4).y() + J(5).y()) + 0.07f;
    t.skirt_center_z = z_c;
    geometry::KdTree tree(body_rest);
    std::vector<std::vector<float>> radius(static_cast<size_t>(rings));
    for (int i = 0; i < rings; ++i) {
      const float y = y_top + (y_hem - y_top) * i / (rings - 1);
      std::vector<float> h(static_cast<size_t>(ring_segments), 0.05f);
      for (int64_t v = 0; v < nb; ++v) {
        const int part = body_parts[static_cast<size_t>(v)];
        if (!(part == 1 || part == 6 || part == 7) || std::abs(body_rest(v, 1) - y) > 0.03f) continue;
        for (int s = 0; s < ring_segments; ++s) {
          const float a = 2 * kPi * s / ring_segments;
          h[static_cast<size_t>(s)] =
              std::max(h[static_cast<size_t>(s)], body_rest(v, 0) * std::sin(a) + (body_rest(v, 2) - z_c) * std::cos(a));
        }
      }
      h = smooth_ring(h, 4);
      auto& r = radius[static_cast<size_t>(i)];
      r.resize(static_cast<size_t>(ring_segments));
      for (int s = 0; s < ring_segments; ++s) {
        const float own = h[static_cast<size_t>(s)] + (i == 0 ? 0.006f : 0.02f);
        const float flared = i == 0 ? own : radius[static_cast<size_t>(i - 1)][static_cast<size_t>(s)] + 0.28f * (y_hem - y_top) / (rings - 1) * -1.0f;
        r[static_cast<size_t>(s)] = std::max(own, flared);
      }
    }
    // Vertices: outer rings, then inner rings (4 mm inside), both rings x segments.
    const int per_sheet = rings * ring_segments;
    skirt.resize(2 * per_sheet, 3);
    t.skirt_angle.resize(2 * per_sheet);
    t.skirt_depth.resize(2 * per_sheet);
    t.skirt_radial.resize(2 * per_sheet, 3);
    skirt_w.resize(2 * per_sheet, 55);
    for (int sheet = 0; sheet < 2; ++sheet)
      for (int i = 0; i < rings; ++i)
        for (int s = 0; s < ring_segments; ++s) {
          const int idx = sheet * per_sheet + i * ring_segments + s;
          const float a = 2 * kPi * s / ring_segments, depth = static_cast<float>(i) / (rings - 1);
          const float y = y_top + (y_hem - y_top) * depth;
          const float r = radius[static_cast<size_t>(i)][static_cast<size_t>(s)] - (sheet == 1 ? 0.004f : 0.0f) +
                          0.006f * depth * std::sin(12 * a);  // pleats
          skirt.row(idx) << r * std::sin(a), y, z_c + r * std::cos(a);
          t.skirt_angle[idx] = a;
          t.skirt_depth[idx] = depth;
          t.skirt_radial.row(idx) << std::sin(a), 0, std::cos(a);
        }
    // Weights: the top ring copies the nearest body vertex; lower rings blend towards a mix of
    // the pelvis and the two hips by side (left = +x), at most half on the hips: the skirt
    // follows the thighs partly and never tears between them.
    for (int s = 0; s < ring_segments; ++s) {
      const Eigen::Vector3f top = skirt.row(s).transpose();
      const Eigen::Vector3f probe = top - 0.01f * Eigen::Vector3f(skirt.row(s).x(), 0, skirt.row(s).z() - z_c).normalized();
      const int64_t nearest = tree.nearest(probe.data());
      const float a = 2 * kPi * s / ring_segments, left = smoothstep(-0.6f, 0.6f, std::sin(a));
      for (int sheet = 0; sheet < 2; ++sheet)
        for (int i = 0; i < rings; ++i) {
          const int idx = sheet * per_sheet + i * ring_segments + s;
          const float alpha = 0.5f * smoothstep(0.0f, 1.0f, static_cast<float>(i) / (rings - 1));
          Eigen::RowVectorXf w = (1 - alpha) * body_w.row(nearest);
          w[1] += alpha * left;
          w[2] += alpha * (1 - left);
          skirt_w.row(idx) = w / w.sum();
        }
    }
    auto quad = [&](int a, int b, int c, int d, bool flip) {  // a-b-c-d counter-clockwise seen from outside
      if (flip) std::swap(b, d);
      skirt_f.push_back({a, b, c});
      skirt_f.push_back({a, c, d});
    };
    for (int sheet = 0; sheet < 2; ++sheet)
      for (int i = 0; i + 1 < rings; ++i)
        for (int s = 0; s < ring_segments; ++s) {
          const int s1 = (s + 1) % ring_segments, base = sheet * per_sheet;
          const int a = base + i * ring_segments + s, b = base + (i + 1) * ring_segments + s;
          const int c = base + (i + 1) * ring_segments + s1, d = base + i * ring_segments + s1;
          quad(a, b, c, d, sheet == 1);  // outer faces out, inner faces in (towards the legs)
        }
    for (int s = 0; s < ring_segments; ++s) {  // hem joining the two sheets
      const int s1 = (s + 1) % ring_segments, last = (rings - 1) * ring_segments;
      quad(last + s, per_sheet + last + s, per_sheet + last + s1, last + s1, false);
    }
  }

  // Assemble.
  const int64_t ns = skirt.rows(), nc = nb + ns;
  t.rest.resize(nc, 3);
  for (int64_t v = 0; v < nb; ++v) t.rest.row(v) = body_rest.row(v) + thick[v] * t.body_normals.row(v);
  if (ns) t.rest.bottomRows(ns) = skirt;
  t.weights.resize(nc, 55);
  t.weights.topRows(nb) = body_w;
  if (ns) t.weights.bottomRows(ns) = skirt_w;
  t.material = mat;
  t.material.resize(static_cast<size_t>(nc), Skirt);
  const std::vector<int> parts = body::vertex_parts_from_weights(t.weights);
  t.parts.resize(nc);
  for (int64_t v = 0; v < nc; ++v) t.parts[v] = parts[static_cast<size_t>(v)];
  t.faces.resize(R.faces.rows() + static_cast<int64_t>(skirt_f.size()), 3);
  t.faces.topRows(R.faces.rows()) = R.faces;
  for (size_t f = 0; f < skirt_f.size(); ++f)
    t.faces.row(R.faces.rows() + static_cast<int64_t>(f)) << static_cast<int>(nb) + skirt_f[f][0],
        static_cast<int>(nb) + skirt_f[f][1], static_cast<int>(nb) + skirt_f[f][2];

  // Palettes from the seed.
  Rng rng(o.seed, 77);
  const Eigen::Vector3f skins[] = {rgb(233, 192, 168), rgb(198, 145, 108), rgb(141, 94, 64), rgb(96, 62, 42)};
  const Eigen::Vector3f brights[] = {rgb(200, 40, 40), rgb(40, 90, 190), rgb(30, 140, 80), rgb(230, 180, 30),
                                     rgb(120, 50, 160), rgb(240, 240, 235)};
  const Eigen::Vector3f darks[] = {rgb(30, 40, 80), rgb(50, 50, 55), rgb(90, 60, 40), rgb(20, 70, 60)};
  auto pick = [&](const Eigen::Vector3f* arr, int n) { return arr[rng.below(static_cast<uint64_t>(n))]; };
  t.palette[Skin][0] = pick(skins, 4);
  t.palette[Shirt][0] = pick(brights, 6);
  t.palette[Shirt][1] = pick(darks, 4);
  t.palette[Shirt][2] = rgb(250, 250, 250);
  t.palette[Trousers][0] = pick(darks, 4);
  t.palette[Trousers][1] = t.palette[Trousers][0] * 0.7f + rgb(60, 60, 60) * 0.3f;
  t.palette[Trousers][2] = rgb(200, 170, 60);
  t.palette[Skirt][0] = pick(brights, 6);
  t.palette[Skirt][1] = t.palette[Skirt][0] * 0.5f;
  t.palette[Skirt][2] = rgb(245, 245, 240);
  t.palette[Hair][0] = pick(darks, 4) * 0.6f;
  t.palette[Hair][1] = rgb(160, 120, 70);
  t.palette[Shoes][0] = rgb(35, 35, 38);
  t.palette[Shoes][1] = rgb(235, 235, 235);
  t.palette[Eye][0] = rgb(245, 245, 240);
  t.palette[Eye][1] = rgb(70, 110, 60);
  t.palette[Eye][2] = rgb(10, 10, 10);
  t.palette[Lips][0] = t.palette[Skin][0].cwiseProduct(rgb(230, 140, 140));
  t.colors.resize(nc, 3);
  for (int64_t v = 0; v < nc; ++v) {
    const Eigen::Vector3f c = t.color_at(t.material[static_cast<size_t>(v)], t.rest.row(v).transpose());
    t.colors.row(v) = (c * 255.0f).array().round().max(0.0f).min(255.0f).cast<uint8_t>().matrix().transpose();
  }
  t.model_weights = W0;
  return t;
}

MatX3f pose_clothed(const ClothedTemplate& t, const body::SmplxOutput& out, const float* bp,
                    const Eigen::Vector3f& transl) {
  SPA_CHECK(out.vertices.dim() == 3 && out.vertices.size(0) == 1, "pose_clothed: expected a B = 1 forward pass");
  const MatX3f P = to_matx3f(out.vertices[0]);
  const Refined& R = t.refined;
  if (t.options.outfit == "none") return R.apply(P);  // exactly on the posed body surface
  const MatXf A = flat_transforms(out.A[0]);                  // [55,12]
  const MatXf T0 = t.model_weights * A;                       // [V,12]
  // Unpose the posed model vertices: v_posed = R^-1 (P - transl - t): rest positions with this
  // frame's expression and pose correctives, which bare skin must reproduce.
  MatX3f v_posed(P.rows(), 3);
  for (int64_t v = 0; v < P.rows(); ++v) {
    Eigen::Map<const Eigen::Matrix<float, 3, 4, Eigen::RowMajor>> M(T0.row(v).data());
    const Eigen::Vector3f q = P.row(v).transpose() - transl - M.col(3);
    v_posed.row(v) = M.leftCols<3>().partialPivLu().solve(q).transpose();
  }
  MatX3f x(t.num_vertices(), 3);
  x.topRows(t.num_body) = R.apply(v_posed);
  // Folds (eq.-free, a visual model): amplitude and phase follow the driving joint angles.
  auto at = [&](int j, int k) { return bp[(j - 1) * 3 + k]; };
  float drive[kNumDrivers];
  drive[SleeveL] = std::abs(at(18, 1)) + 0.5f * std::abs(at(16, 2) + 0.85f);
  drive[SleeveR] = std::abs(at(19, 1)) + 0.5f * std::abs(at(17, 2) - 0.85f);
  drive[LegL] = std::abs(at(4, 0)) + 0.5f * std::abs(at(1, 0));
  drive[LegR] = std::abs(at(5, 0)) + 0.5f * std::abs(at(2, 0));
  drive[Torso] = std::abs(at(3, 0) + at(6, 0) + at(9, 0)) + 0.25f * (std::abs(at(16, 2)) + std::abs(at(17, 2)));
  const float wavelength[kNumDrivers] = {0.035f, 0.035f, 0.045f, 0.045f, 0.06f};
  for (int64_t v = 0; v < t.num_body; ++v) {
    float off = t.thickness[v];
    const int d = t.fold_driver[static_cast<size_t>(v)];
    if (d >= 0) {
      const float amp = t.options.fold_scale * std::min(0.004f * drive[d], 0.006f) * t.fold_mask[v];
      off += amp * (0.5f + 0.5f * std::sin(2 * kPi * t.fold_coord[v] / wavelength[d] + 2.0f * drive[d]));
    }
    x.row(v) += off * t.body_normals.row(v);
  }
  const int64_t ns = t.num_vertices() - t.num_body;
  if (ns) {
    // Skirt pleats deepen and travel with the difference of the hip angles (the legs push it).
    const float swing = std::abs(at(1, 0) - at(2, 0)) + 0.5f * (std::abs(at(1, 2)) + std::abs(at(2, 2)));
    for (int64_t i = 0; i < ns; ++i) {
      const int64_t v = t.num_body + i;
      const float a = t.skirt_angle[i], depth = t.skirt_depth[i];
      const float pleat = t.options.fold_scale * 0.008f * depth * swing * std::sin(12 * a + 3 * swing);
      x.row(v) = t.rest.row(v) + pleat * t.skirt_radial.row(i);
    }
  }
  const MatXf T = t.weights * A;  // [Vc,12]
  MatX3f posed(t.num_vertices(), 3);
  for (int64_t v = 0; v < t.num_vertices(); ++v) {
    Eigen::Map<const Eigen::Matrix<float, 3, 4, Eigen::RowMajor>> M(T.row(v).data());
    posed.row(v) = (M.leftCols<3>() * x.row(v).transpose() + M.col(3) + transl).transpose();
  }
  return posed;
}

Mesh canonical_mesh(const ClothedTemplate& t) {
  Mesh m;
  m.vertices = t.rest;
  m.faces = t.faces;
  m.normals = per_vertex_normals(m.vertices, m.faces);
  m.colors = t.colors;
  m.labels = t.parts;
  VecXf material(t.num_vertices()), thickness = VecXf::Zero(t.num_vertices());
  for (int64_t v = 0; v < t.num_vertices(); ++v) material[v] = t.material[static_cast<size_t>(v)];
  thickness.head(t.num_body) = t.thickness;
  m.vertex_properties["material"] = material;
  m.vertex_properties["thickness"] = thickness;
  return m;
}

}  // namespace spa::synth::detail
