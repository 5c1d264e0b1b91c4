// spa.render: spa's offscreen ray-cast renderer (render/renderer.h) as an (H, W, 3) uint8 image.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstring>

#include "bindings.h"
#include "convert.h"
#include "spa/render/renderer.h"

namespace spa::python {

namespace {

py::array render(const py::object& mesh_obj, int width, int height, const std::string& color, float yaw, float pitch,
                 float fov, int supersample, const std::array<int, 3>& background) {
  const Mesh mesh = mesh_from_py(mesh_obj, "spa.render mesh");
  if (mesh.num_vertices() == 0) throw py::value_error("spa.render mesh: no vertices (nothing to frame)");
  // The camera frames the box in float32: its extent must be finite there too.
  const Eigen::Array3f lo = mesh.vertices.colwise().minCoeff().transpose().array();
  const Eigen::Array3f hi = mesh.vertices.colwise().maxCoeff().transpose().array();
  if (!((hi - lo).isFinite().all()) || !std::isfinite((hi - lo).matrix().norm()))
    throw py::value_error(fmt::format("spa.render mesh: the vertices span ({}, {}, {}) .. ({}, {}, {}), too wide for "
                                      "float32", lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()));
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw py::value_error(fmt::format("spa.render: width x height = {}x{} (each side 1..16384)", width, height));
  const auto& modes = render::color_modes();
  if (std::find(modes.begin(), modes.end(), color) == modes.end())
    throw py::value_error(fmt::format("spa.render: color '{}' (valid: {})", color, fmt::join(modes, ", ")));
  if (!(fov >= 0 && fov < 180) || supersample < 1 || supersample > 8)
    throw py::value_error(fmt::format("spa.render: fov = {} (0..180, 0 = orthographic), supersample = {} (1..8)", fov,
                                      supersample));
  if (!std::isfinite(yaw) || !std::isfinite(pitch))
    throw py::value_error(fmt::format("spa.render: yaw = {}, pitch = {} (finite degrees)", yaw, pitch));
  // Each ray is traced on the CPU: past a billion (32768^2) the call would run for hours.
  const double rays = double(width) * height * supersample * supersample;
  if (rays > double(1 << 30))
    throw py::value_error(fmt::format("spa.render: width x height x supersample^2 = {}x{}x{}^2 = {:.3g} rays (at most "
                                      "2^30 = 1073741824)", width, height, supersample, rays));
  require_memory(2.0 * width * height * 3, fmt::format("spa.render: a {}x{} image (width x height)", width, height));
  render::RenderOptions o;
  o.width = width;
  o.height = height;
  o.color = color;
  o.yaw_deg = yaw;
  o.pitch_deg = pitch;
  o.fov_deg = fov;
  o.supersample = supersample;
  for (int c = 0; c < 3; ++c) {
    if (background[c] < 0 || background[c] > 255)
      throw py::value_error(fmt::format("spa.render: background {} (each 0..255)", fmt::join(background, ", ")));
    o.background[c] = static_cast<uint8_t>(background[c]);
  }
  Image img;
  {
    py::gil_scoped_release release;
    img = mesh.num_faces() > 0 ? render::render_mesh(mesh, o) : render::render_points(mesh, o);
  }
  py::array_t<uint8_t> out({img.height, img.width, img.channels});
  std::memcpy(out.mutable_data(), img.pixels.data(), img.pixels.size());
  return out;
}

}  // namespace

void bind_render(py::module_& m) {
  m.def("render", &render, py::arg("mesh"), py::arg("width") = 512, py::arg("height") = 512,
        py::arg("color") = "vertex", py::arg("yaw") = 0.0f, py::arg("pitch") = 0.0f, py::arg("fov") = 30.0f,
        py::arg("supersample") = 2, py::arg("background") = std::array<int, 3>{255, 255, 255},
        R"(Renders a mesh or points to an RGB image.

Parameters
----------
mesh : dict, tuple or (N, 3) array_like
    A dict as spa.io.read_ply returns, a tuple (V, F[, colours]) as Avatar.mesh returns, or points
    ((N, 3), or a mesh without faces). Vertices (V, 3) finite real numbers, metres (any float or
    int dtype and layout), faces (F, 3) integers in 0..V-1, colours (V, 3) uint8 or floats 0..1.
width, height : int
    Image size in pixels, 1..16384.
color : str
    'vertex', 'texture', 'labels', 'normals' or 'grey'.
yaw, pitch : float
    Camera rotation about the body, finite degrees.
fov : float
    Vertical field of view, degrees in 0..180 (0 = orthographic).
supersample : int
    Rays per pixel and axis, 1..8 (width x height x supersample^2 at most 2^30 rays).
background : sequence of 3 int
    RGB 0..255.

Returns
-------
(height, width, 3) uint8
    The RGB image.)");
}

}  // namespace spa::python
