// X-Humans subjects (docs/METHOD.md section 11): gender.txt, mean_shape_smplx.npy, train/ and test/
// with one folder per take; per take meshes in meshes_pkl/ (+ atlas pickles), meshes_ply/ or
// meshes_obj/ (+ MTL + JPEG atlas), and SMPL-X fits in SMPLX/mesh-fNNNNN_smplx.pkl. Meshes and
// fits are matched by frame id (the NNNNN), never by sort order.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "spa/core/fs.h"
#include "spa/data/atlas_convention.h"
#include "spa/data/scan_frame.h"

namespace spa::data {

struct FrameRef {
  fs::path mesh, params;
  std::string take, frame_id;
  fs::path texture;  // meshes_pkl: the atlas pickle; empty otherwise
};

struct XHumansSubject {
  fs::path root;
  std::string gender;
  std::vector<float> mean_betas;
  std::vector<FrameRef> train, test;
  std::string mesh_format;  // "pkl", "ply" or "obj", as used
};

struct XHumansOptions {
  // Which mesh folder to read: "auto" (meshes_pkl, else meshes_ply, else meshes_obj, per take),
  // "pkl", "ply" or "obj".
  std::string mesh_format = "auto";
  // Compare one pkl frame's atlas colours with its meshes_ply partner and warn when another
  // convention matches them better (check_atlas_convention).
  bool check_atlas = true;
};

// Indexes a subject folder; throws naming the missing file or folder, or the frame whose mesh or
// SMPL-X partner is missing.
XHumansSubject open_xhumans(const fs::path& root, const XHumansOptions& options = {});

struct LoadFrameOptions {
  bool regions = false;  // also label every scan vertex with its region (needs a forward pass)
};

// Reads the mesh (with its texture or vertex colours) and the SMPL-X fit of one frame. Throws
// naming the file and key for missing keys, wrong shapes, an empty mesh or non-finite values.
ScanFrame load_frame(const FrameRef& ref, const body::SmplxModel& model, const LoadFrameOptions& options = {});

// Reads one meshes_pkl scan: dict with vertices (V,3), faces (F,3), optional normals (V,3) and
// uvs (V,2, clipped to [0, 1]), and the atlas pickle (H,W,3 or H,W,4 uint8 or float; empty path =
// none). The returned texture is in the OBJ convention (row 0 = top = v 1): the pickled array is
// flipped top-bottom on the way in (see xhumans_atlas_to_image).
Mesh read_xhumans_pkl_mesh(const fs::path& mesh_pkl, const fs::path& atlas_pkl);

// The X-Humans atlas convention, as X-Avatar's data_process/preprocess_XHumans.py reads it: the
// pickled array is flipped top-bottom before a standard OpenGL-convention uv lookup, so the raw
// array's row v (H-1), column u (W-1) holds the colour of (u, v); meshes_obj/atlas-f*.jpg is
// written already flipped. Converts a raw pickled array to an image in the OBJ convention (the
// flip is its own inverse: the writer uses it the other way).
Image xhumans_atlas_to_image(const Image& raw_atlas);

// Loads the first frame that has both a meshes_pkl scan and a meshes_ply partner and compares
// their colourings (compare_atlas_with_vertex_colors); logs one warning naming the atlas file and
// the reading that would match when they disagree. nullopt when no frame has both (or a file
// cannot be read: the frame's own load reports that).
std::optional<AtlasConventionReport> check_atlas_convention(const XHumansSubject& subject);

// "mesh-f00012.pkl" -> "00012", "mesh-f00012_smplx.pkl" -> "00012"; empty if the name does not
// follow the X-Humans pattern.
std::string xhumans_frame_id(const fs::path& file);

}  // namespace spa::data
