// Ground truth for thin garments (issue #21): closed shells a few millimetres thick, built as
// exact triangle meshes, so that a mesher's output can be compared with the true surface. The two
// sides of a shell carry opposite normals, the case a coarse Poisson grid cancels.
// Shapes: V vertices, F faces.
#pragma once
#include "spa/core/mesh.h"

namespace spa::synth {

// A flat sheet: a box width (x) by depth (z) by thickness (y), centred at the origin, each face
// split into a grid of about `cell` metres (outward, closed, 12 x cells^2 triangles).
Mesh make_thin_sheet(double width, double depth, double thickness, double cell = 0.01);

struct SkirtShape {
  double top_radius = 0.16;    // metres, at y = 0
  double hem_radius = 0.30;    // at y = -length
  double length = 0.50;
  double thickness = 0.003;    // wall thickness along the wall normal
  int flutes = 12;             // radial folds, deepening towards the hem
  double flute_depth = 0.025;  // fold amplitude at the hem, metres
  int rings = 100, segments = 360;
};

// A fluted, flared skirt: outer and inner walls (the inner one `thickness` inside along the
// outer wall's normal) joined by a waist rim and a hem rim; one closed, manifold piece of genus 1.
Mesh make_fluted_skirt(const SkirtShape& shape = {});

}  // namespace spa::synth
