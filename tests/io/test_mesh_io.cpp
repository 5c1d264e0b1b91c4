// PLY / OBJ / PNG / JPEG round trips, hand-written files in the variants other tools write, and
// malformed inputs.
#include <gtest/gtest.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/image_io.h"
#include "spa/io/mesh_io.h"
#include "spa/io/obj.h"
#include "spa/io/ply.h"
#include "test_util.h"

namespace spa::io {
namespace {

using test::TempDir;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// A tetrahedron with every optional attribute.
Mesh tetra() {
  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1.f / 3;
  m.faces.resize(4, 3);
  m.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  m.normals = per_vertex_normals(m.vertices, m.faces);
  m.colors.resize(4, 3);
  m.colors << 255, 0, 0, 0, 255, 0, 0, 0, 255, 12, 34, 56;
  m.labels.resize(4);
  m.labels << 0, 3, 7, -1;
  m.vertex_properties["density"] = VecXf::LinSpaced(4, 0.1f, 0.7f);
  m.vertex_properties["opacity"] = VecXf::Constant(4, 0.5f);
  return m;
}

void expect_same(const Mesh& a, const Mesh& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.vertex_properties.size(), b.vertex_properties.size());
  for (const auto& [k, v] : a.vertex_properties) EXPECT_EQ(v, b.vertex_properties.at(k)) << k;
}

TEST(Ply, RoundTripsBinaryAndAscii) {
  TempDir dir("ply");
  const Mesh m = tetra();
  for (bool binary : {true, false}) {
    const auto p = dir / (binary ? "b.ply" : "a.ply");
    write_ply(p, m, binary);
    const std::string head = read_file_text(p).substr(0, 40);
    EXPECT_NE(head.find(binary ? "binary_little_endian" : "ascii"), std::string::npos) << head;
    expect_same(read_ply(p), m);
  }
  // Points only (F = 0), through the extension dispatch.
  Mesh pts;
  pts.vertices = m.vertices;
  write_mesh(dir / "pts.PLY", pts);
  const Mesh r = read_mesh(dir / "pts.PLY");
  EXPECT_EQ(r.num_faces(), 0);
  EXPECT_EQ(r.vertices, pts.vertices);
  EXPECT_FALSE(r.has_normals());
}

TEST(Ply, ReadsVariantsOtherToolsWrite) {
  // Quads, "vertex_index", double coordinates, float colours, an unknown element, CRLF lines.
  const std::string ascii =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 4\r\nproperty double x\r\n"
      "property double y\r\nproperty double z\r\nproperty float red\r\nproperty float green\r\n"
      "property float blue\r\nproperty float quality\r\nelement face 1\r\nproperty list uchar uint vertex_index\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n"
      "0 0 0 1 0 0 0.5\r\n1 0 0 0 1 0 1.5\r\n1 1 0 0 0 1 2.5\r\n0 1 0 1 1 1 3.5\r\n4 0 1 2 3\r\n0 1\r\n";
  const Mesh m = parse_ply(reinterpret_cast<const uint8_t*>(ascii.data()), ascii.size(), "quad.ply");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.colors.row(3), (Eigen::Matrix<uint8_t, 1, 3>(255, 255, 255)));
  EXPECT_EQ(m.vertex_properties.at("quality")[2], 2.5f);

  // Binary big-endian, as some scanners write it.
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                   "property float z\nproperty int label\nelement face 1\nproperty list uchar int vertex_indices\n"
                   "end_header\n";
  auto put_be = [&](const void* p, int n) {
    const auto* b = static_cast<const char*>(p);
    for (int i = n - 1; i >= 0; --i) be += b[i];
  };
  for (int v = 0; v < 3; ++v) {
    const float xyz[3] = {float(v), float(v) * 2, -1.f};
    for (float f : xyz) put_be(&f, 4);
    const int32_t label = 100 + v;
    put_be(&label, 4);
  }
  be += char(3);
  for (int32_t i : {0, 1, 2}) put_be(&i, 4);
  const Mesh b = parse_ply(reinterpret_cast<const uint8_t*>(be.data()), be.size(), "be.ply");
  EXPECT_EQ(b.vertices(2, 1), 4.f);
  EXPECT_EQ(b.labels[1], 101);
  EXPECT_EQ(b.faces.row(0), Eigen::RowVector3i(0, 1, 2));
}

TEST(Ply, MalformedInputsGiveErrors) {
  const std::string bin = serialize_ply(tetra(), true);
  for (size_t n = 0; n < bin.size(); ++n)
    EXPECT_THROW(parse_ply(reinterpret_cast<const uint8_t*>(bin.data()), n, "cut.ply"), Error) << n;
  std::string bad = bin;
  bad[bad.size() - 1] = 9;  // last face index 9 >= V = 4
  const std::string err = error_of([&] { parse_ply(reinterpret_cast<const uint8_t*>(bad.data()), bad.size(), "idx.ply"); });
  EXPECT_NE(err.find("idx.ply"), std::string::npos) << err;
  EXPECT_NE(err.find("face 3"), std::string::npos) << err;
  const std::string huge = "ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\nproperty float x\n"
                           "property float y\nproperty float z\nend_header\n";
  EXPECT_THROW(parse_ply(reinterpret_cast<const uint8_t*>(huge.data()), huge.size(), "huge.ply"), Error);
  const std::string nan = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                          "property float z\nend_header\nnan 0 0\n";
  EXPECT_THROW(parse_ply(reinterpret_cast<const uint8_t*>(nan.data()), nan.size(), "nan.ply"), Error);
  EXPECT_NE(error_of([&] { read_mesh("x.stl"); }).find("unsupported mesh format"), std::string::npos);
}

TEST(Obj, RoundTripsWithTextureUvsNormalsAndColours) {
  TempDir dir("obj");
  Mesh m = tetra();
  m.labels.resize(0);
  m.vertex_properties.clear();
  m.uvs.resize(5, 2);
  m.uvs << 0, 0, 1, 0, 0, 1, 1, 1, 0.5, 0.25;
  m.face_uvs.resize(4, 3);
  m.face_uvs << 0, 2, 1, 0, 1, 3, 0, 4, 2, 1, 2, 3;
  m.texture = Image(4, 2, 3);
  for (size_t i = 0; i < m.texture.pixels.size(); ++i) m.texture.pixels[i] = static_cast<uint8_t>(i * 10);
  write_mesh(dir / "t.obj", m);
  EXPECT_TRUE(fs::exists(dir / "t.mtl"));
  EXPECT_TRUE(fs::exists(dir / "t.png"));
  const Mesh r = read_mesh(dir / "t.obj");
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_EQ(r.uvs, m.uvs);
  EXPECT_EQ(r.face_uvs, m.face_uvs);
  EXPECT_EQ(r.colors, m.colors);
  EXPECT_TRUE(r.normals.isApprox(m.normals, 1e-6f));
  EXPECT_EQ(r.texture.width, 4);
  EXPECT_EQ(r.texture.height, 2);
  EXPECT_EQ(r.texture.pixels, m.texture.pixels);
}

TEST(Obj, ParsesPolygonsNegativeIndicesAndReportsBadLines) {
  const std::string text =
      "# quad\nmtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\ng quad\nusemtl none\n"
      "f -4//1 -3//1 -2//1 -1//1\n";
  const Mesh m = parse_obj(text, "quad.obj");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.normals(2, 2), 1.f);
  const std::string err = error_of([] { parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "bad.obj"); });
  EXPECT_NE(err.find("bad.obj: line 3"), std::string::npos) << err;
  EXPECT_NE(err.find("out of range"), std::string::npos) << err;
  EXPECT_THROW(parse_obj("v 0 0 zero\n", "num.obj"), Error);
  EXPECT_THROW(parse_obj("v 0 0 0\nf 1 1\n", "short.obj"), Error);
}

TEST(Image, PngRoundTripsAndJpegIsClose) {
  TempDir dir("img");
  for (int c : {1, 3, 4}) {
    Image im(7, 5, c);
    for (size_t i = 0; i < im.pixels.size(); ++i) im.pixels[i] = static_cast<uint8_t>((i * 37) % 256);
    const auto p = dir / ("c" + std::to_string(c) + ".png");
    write_png(p, im);
    const Image r = read_image(p);
    EXPECT_EQ(r.channels, c);
    EXPECT_EQ(r.pixels, im.pixels) << c;
  }
  Image smooth(32, 16, 3);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) {
      uint8_t* px = smooth.at(x, y);
      px[0] = static_cast<uint8_t>(x * 8);
      px[1] = static_cast<uint8_t>(y * 16);
      px[2] = 128;
    }
  write_jpeg(dir / "s.jpg", smooth, 95);
  const Image j = read_image(dir / "s.jpg");
  ASSERT_EQ(j.pixels.size(), smooth.pixels.size());
  double err = 0;
  for (size_t i = 0; i < j.pixels.size(); ++i) err += std::abs(int(j.pixels[i]) - int(smooth.pixels[i]));
  EXPECT_LT(err / j.pixels.size(), 4.0);
  const std::vector<uint8_t> junk = {0x89, 'P', 'N', 'G', 1, 2, 3};
  const std::string e = error_of([&] { decode_image(junk.data(), junk.size(), "junk.png"); });
  EXPECT_NE(e.find("junk.png"), std::string::npos) << e;
  EXPECT_THROW(write_png(dir / "empty.png", Image()), Error);
}

}  // namespace
}  // namespace spa::io
