// Offscreen CPU rendering of meshes and point clouds by ray casting with Embree 3 (issue #6):
// Lambert shading with ambient light and a headlight, coloured by vertex colours / texture,
// part labels (8 distinct colours) or normals. Images are RGB (RGBA with `alpha`).
#pragma once
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "spa/core/image.h"
#include "spa/core/mesh.h"
#include "spa/render/camera.h"

namespace spa::render {

using Rgb = std::array<uint8_t, 3>;

struct RenderOptions {
  int width = 512, height = 512;
  // vertex: vertex colours, else the texture (uvs + atlas), else grey; texture: the atlas only;
  // labels: Mesh::labels in label_color(); normals: world normal * 0.5 + 0.5 (unshaded); grey.
  std::string color = "vertex";
  float yaw_deg = 0, pitch_deg = 0;
  float fov_deg = 30;        // vertical; 0 = orthographic
  float margin = 1.08f;      // framing slack (camera.h)
  int supersample = 2;       // rays per pixel = supersample^2 (anti-aliasing); 1 = pixel centres
  bool alpha = false;        // RGBA output, A = coverage (silhouette mask)
  Rgb background = {255, 255, 255};
  float ambient = 0.3f;      // share of light that does not depend on the normal
  float point_radius = 0;    // render_points: sphere radius in metres, 0 = from the point spacing
  // Box to frame instead of the object's own bounding box (e.g. one camera for prediction and
  // ground truth, or a turntable that does not zoom). Empty = the object's box.
  Eigen::AlignedBox3f frame_box;
};

// The colour modes accepted by RenderOptions::color.
const std::vector<std::string>& color_modes();

// Eight well-separated colours for part labels (label mod 8; negative labels are grey).
Rgb label_color(int label);

// The camera render_mesh / render_points use for `box` under `options`.
Camera render_camera(const Eigen::AlignedBox3f& box, const RenderOptions& options);

// mesh: V >= 1 vertices, F >= 1 faces. Faces are shaded two-sided.
Image render_mesh(const Mesh& mesh, const RenderOptions& options);

// points: a Mesh whose vertices are the points (faces ignored); drawn as shaded spheres, shaded
// with the points' normals when present. Colours as for render_mesh (per point).
Image render_points(const Mesh& points, const RenderOptions& options);

// Renders `n` views at yaw = options.yaw_deg + 360 * i / n, all framed by the same box (the
// bounding box of the object turned about its vertical axis), as a contact sheet.
Image render_turntable(const Mesh& mesh_or_points, int n, int columns, const RenderOptions& options);

// Images laid out left to right, top to bottom in cells of the largest image size, centred;
// empty cells are white. Output channels = max over inputs (1 -> 3 promotes grey to RGB).
Image contact_sheet(const std::vector<Image>& images, int columns, Rgb background = {255, 255, 255});

// Images next to each other (e.g. prediction | ground truth), with an optional caption above each.
Image side_by_side(const std::vector<Image>& images, const std::vector<std::string>& captions = {},
                   Rgb background = {255, 255, 255});

}  // namespace spa::render
