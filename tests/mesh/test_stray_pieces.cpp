// mesh/stray_pieces.h and mesh/face_subset.h: small pieces only one kind of point supports go,
// everything else stays; a face subset keeps its vertices' attributes.
#include <gtest/gtest.h>

#include "spa/core/error.h"
#include "spa/mesh/face_subset.h"
#include "spa/mesh/mesh_checks.h"
#include "spa/mesh/mesher.h"
#include "spa/mesh/stray_pieces.h"
#include "spa/synth/analytic_shapes.h"

namespace spa::mesh {
using namespace spa::synth;
namespace {

// A 0.5 m sphere and a 2.5 cm one beside it, sampled and meshed (two pieces: the points support
// the small one, the mesher keeps it).
struct TwoPieces {
  MatX3f points, normals;
  Mesh mesh;
  Eigen::Vector3f small_centre{0.6f, 0, 0};
  std::vector<uint8_t> near_small() const {
    std::vector<uint8_t> k(static_cast<size_t>(points.rows()));
    for (int64_t i = 0; i < points.rows(); ++i) k[static_cast<size_t>(i)] = (points.row(i).transpose() - small_centre).norm() < 0.04f;
    return k;
  }
  int64_t vertices_near_small(const Mesh& m) const {
    int64_t n = 0;
    for (int64_t v = 0; v < m.num_vertices(); ++v) n += (m.vertices.row(v).transpose() - small_centre).norm() < 0.04f;
    return n;
  }
};

const TwoPieces& two_pieces() {
  static const TwoPieces t = [] {
    TwoPieces out;
    AnalyticShape shape;
    SdfPrimitive big, small;
    big.a = big.b = Eigen::Vector3f(0, 0, 0);
    big.ra = big.rb = 0.5f;
    small.a = small.b = out.small_centre;
    small.ra = small.rb = 0.025f;
    shape.parts = {big, small};
    sample_mesh_surface(mesh_analytic_shape(shape, 0.01), 40000, 1, &out.points, &out.normals);
    out.mesh = reconstruct_surface(out.points, out.normals);
    return out;
  }();
  return t;
}

StrayPieceOptions options() {
  StrayPieceOptions o;
  o.radius = 0.01;
  return o;
}

TEST(StrayPieces, APieceOnlyTheKindSupportsIsDropped) {
  const TwoPieces& t = two_pieces();
  ASSERT_EQ(check_topology(t.mesh).components, 2);
  ASSERT_GT(t.vertices_near_small(t.mesh), 20);
  Mesh m = t.mesh;
  EXPECT_EQ(drop_stray_pieces(t.points, t.near_small(), options(), &m), 1);
  const TopologyReport r = check_topology(m);
  EXPECT_EQ(r.components, 1) << r.summary();
  EXPECT_TRUE(r.watertight_outward()) << r.summary();
  EXPECT_EQ(t.vertices_near_small(m), 0);
  EXPECT_EQ(m.num_vertices(), t.mesh.num_vertices() - t.vertices_near_small(t.mesh)) << "the big sphere lost vertices";
  EXPECT_EQ(m.normals.rows(), m.num_vertices());
}

TEST(StrayPieces, OtherSupportLargePiecesAndTheLargestStay) {
  const TwoPieces& t = two_pieces();
  // One point of the other kind on the small piece keeps it (a fingertip the body supports).
  std::vector<uint8_t> mixed = t.near_small();
  for (size_t i = 0; i < mixed.size(); ++i)
    if (mixed[i]) {
      mixed[i] = 0;
      break;
    }
  Mesh m = t.mesh;
  EXPECT_EQ(drop_stray_pieces(t.points, mixed, options(), &m), 0);
  EXPECT_EQ(m.num_faces(), t.mesh.num_faces());
  // Only pieces under max_fraction of the largest are candidates.
  StrayPieceOptions tiny = options();
  tiny.max_fraction = 1e-4;
  EXPECT_EQ(drop_stray_pieces(t.points, t.near_small(), tiny, &m), 0);
  // Every point of the kind: the largest piece stays, the small one goes.
  const std::vector<uint8_t> all(static_cast<size_t>(t.points.rows()), 1);
  EXPECT_EQ(drop_stray_pieces(t.points, all, options(), &m), 1);
  EXPECT_EQ(check_topology(m).components, 1);
  EXPECT_GT(m.num_vertices(), t.mesh.num_vertices() / 2);
  // No point of the kind: nothing to drop.
  m = t.mesh;
  EXPECT_EQ(drop_stray_pieces(t.points, std::vector<uint8_t>(all.size(), 0), options(), &m), 0);
}

TEST(StrayPieces, BadInputIsAClearError) {
  const TwoPieces& t = two_pieces();
  Mesh m = t.mesh;
  try {
    drop_stray_pieces(t.points, std::vector<uint8_t>(3, 1), options(), &m);
    FAIL() << "no error for 3 flags";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 kind flags for 40000 points"), std::string::npos) << e.what();
  }
  StrayPieceOptions zero;
  EXPECT_THROW(drop_stray_pieces(t.points, t.near_small(), zero, &m), Error);
  EXPECT_EQ(m.num_faces(), t.mesh.num_faces()) << "a rejected call changed the mesh";
}

TEST(FaceSubset, KeptFacesKeepTheirVerticesAttributes) {
  // Two triangles sharing an edge, and a third apart: keep the second and the third.
  Mesh m;
  m.vertices.resize(6, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 5, 0, 0, 5, 1, 0;
  m.faces.resize(3, 3);
  m.faces << 0, 1, 2, 1, 3, 2, 4, 5, 3;
  m.colors.resize(6, 3);
  m.labels.resize(6);
  for (int v = 0; v < 6; ++v) m.colors.row(v).setConstant(static_cast<uint8_t>(10 * v)), m.labels[v] = 100 + v;
  m.vertex_properties["density"] = VecXf::LinSpaced(6, 0, 5);
  EXPECT_EQ(keep_faces({0, 1, 1}, &m), 1);
  ASSERT_EQ(m.num_vertices(), 5);  // vertex 0 only the dropped face used
  ASSERT_EQ(m.num_faces(), 2);
  const float x[5] = {1, 0, 1, 5, 5};
  for (int v = 0; v < 5; ++v) {
    EXPECT_EQ(m.labels[v], 101 + v);
    EXPECT_EQ(m.colors(v, 0), 10 * (v + 1));
    EXPECT_FLOAT_EQ(m.vertex_properties["density"][v], v + 1);
    EXPECT_FLOAT_EQ(m.vertices(v, 0), x[v]);
  }
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 2, 1));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(3, 4, 2));
  EXPECT_THROW(keep_faces({1}, &m), Error);
}

}  // namespace
}  // namespace spa::mesh
