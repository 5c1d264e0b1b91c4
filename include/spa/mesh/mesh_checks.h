// Topology checks for triangle meshes, fast enough for 10^6 faces (Open3D's IsWatertight took
// minutes on 340k faces, docs/METHOD.md section 13). Shapes: V vertices, F faces.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "spa/core/mesh.h"

namespace spa::mesh {

struct TopologyReport {
  int64_t edges = 0;                // distinct undirected edges
  int64_t boundary_edges = 0;       // used by exactly one face (0 for a closed mesh)
  int64_t nonmanifold_edges = 0;    // used by three or more faces
  int64_t misoriented_edges = 0;    // two faces traverse the edge in the same direction
  int64_t degenerate_faces = 0;     // a repeated vertex index
  int64_t components = 0;           // face-connected components
  double signed_volume = 0;         // > 0 when faces are counter-clockwise seen from outside
  bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
  bool oriented() const { return misoriented_edges == 0; }
  // closed, edge-manifold, consistently oriented, no degenerate faces, positive volume.
  bool watertight_outward() const {
    return closed() && oriented() && degenerate_faces == 0 && signed_volume > 0;
  }
  std::string summary() const;
};

// vertices [V,3], faces [F,3].
TopologyReport check_topology(const MatX3f& vertices, const MatX3i& faces);
inline TopologyReport check_topology(const Mesh& m) { return check_topology(m.vertices, m.faces); }

// Face-connected component of every face [F], numbered 0.. in order of first appearance.
// faces [F,3] indices into num_vertices vertices.
std::vector<int> face_components(const MatX3i& faces, int64_t num_vertices);

// Pieces of the mesh apart from its largest (face-connected, by area) with most of their area
// inside `region` (judged at face centres; empty: every piece). A floating finger is one.
int64_t detached_pieces(const Mesh& mesh, const std::function<bool(const Eigen::Vector3f&)>& region = {});

// Signed volume (divergence theorem); positive for an outward-oriented closed mesh.
double signed_volume(const MatX3f& vertices, const MatX3i& faces);

}  // namespace spa::mesh
