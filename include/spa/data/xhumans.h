// X-Humans subjects (METHOD.md section 11): gender.txt, mean_shape_smplx.npy, train/ and test/
// with one folder per take; per take meshes in meshes_pkl/ (+ atlas pickles), meshes_ply/ or
// meshes_obj/ (+ MTL + JPEG atlas), and SMPL-X fits in SMPLX/mesh-fNNNNN_smplx.pkl. Meshes and
// fits are matched by frame id (the NNNNN), never by sort order.
#pragma once
#include <string>
#include <vector>

#include "spa/core/fs.h"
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
// uvs (V,2), and the atlas pickle (H,W,3 or H,W,4 uint8; empty path = none).
Mesh read_xhumans_pkl_mesh(const fs::path& mesh_pkl, const fs::path& atlas_pkl);

// "mesh-f00012.pkl" -> "00012", "mesh-f00012_smplx.pkl" -> "00012"; empty if the name does not
// follow the X-Humans pattern.
std::string xhumans_frame_id(const fs::path& file);

}  // namespace spa::data
