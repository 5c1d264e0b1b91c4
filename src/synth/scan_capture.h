// Private to src/synth: what a real capture does to a clean posed surface, for make-subject's
// `capture` scans (issue #16 section 3). A multi-view rig leaves holes where no camera sees the
// surface (under the arms, the soles, between the thighs); reconstruction leaves floating debris
// and non-manifold fins; texture charts duplicate vertices along their seams; and the vertex
// order of a scan has nothing to do with the body model's. Shapes: V vertices, F faces.
#pragma once
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/rng.h"

namespace spa::synth::detail {

struct CaptureRig {
  int azimuths = 12;                               // cameras around the subject per height
  std::vector<float> heights = {0.15f, 0.8f, 1.45f, 2.1f};  // metres above the lowest point
  float distance = 2.0f;                           // horizontal distance from the subject's centre
  float min_incidence = 0.25f;  // cosine between normal and view ray below which stereo fails (75 deg)
  float floor_contact = 0.015f; // faces this close to the floor facing down touch it: never seen
};

// Faces of (vertices, faces) that at least one camera of the rig sees unoccluded from their
// front side at an incidence the reconstruction copes with (1), or 0. Faces with exempt[f] != 0
// are always kept.
std::vector<char> visible_faces(const MatX3f& vertices, const MatX3i& faces, const std::vector<char>& exempt,
                                const CaptureRig& rig = {});

// The artefacts below keep `source_face` ([F], the template face each scan face copies, for its
// uvs) in step with the faces, and copy colours and labels to new vertices.

// Duplicates every vertex once per extra chart among its faces (chart = the face's first
// vertex label); positions stay identical, so the welded surface is unchanged.
void split_chart_seams(Mesh* scan);

// `count` floating triangles (about 6 mm) 1 to 3 cm off the surface, and `count` fins: a triangle
// on an existing edge, which then has three faces (non-manifold).
void add_debris(int count, Rng& rng, Mesh* scan, std::vector<int>* source_face);

// Random vertex and face order (faces keep their winding).
void shuffle_order(Rng& rng, Mesh* scan, std::vector<int>* source_face);

}  // namespace spa::synth::detail
