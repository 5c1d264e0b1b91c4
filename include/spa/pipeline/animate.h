// Animation (docs/METHOD.md sections 7-8): per frame, pose the avatar's points, mesh them, colour the
// mesh vertices from the posed points, write the mesh; frames are pipelined so that writing (and
// rendering) one frame overlaps posing and meshing the next.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/core/mesh.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/composite_avatar.h"
#include "spa/pipeline/motion_source.h"

namespace spa::pipeline {

struct FixedTopology;  // fixed_topology.h

struct AnimateOptions {
  mesh::MesherOptions mesher;       // backend and its settings ("spectral" by default)
  std::string format = "ply";       // ply | obj (mesh files)
  bool write_points = false;        // also write the posed points (with labels) as PLY
  bool render = false;              // a PNG per frame and a contact sheet
  int color_neighbours = 4;         // K of the inverse-distance colour aggregation (docs/METHOD.md section 7)
  // Drop the small mesh pieces that only stray_candidates support (mesh/stray_pieces.h): garment
  // and body are each one piece, so they are points posed off the surface (spectral mesher only).
  bool drop_strays = true;
  bool verbose = false;             // per-stage timing breakdown
  // Set: each frame's mesh is this rest mesh moved (fixed_topology.h, what the baked glTF holds)
  // instead of a new surface meshed from the posed points.
  const FixedTopology* fixed = nullptr;
  // Sharding over processes (spa animate --dist): this process writes the frames of contiguous
  // block `shard` of `shards` (its meshes and PNGs) and nothing else; the lead then calls
  // finish_animation once every block is written.
  int shard = 0, shards = 1;
};

struct AnimateReport {
  int64_t frames = 0;
  double seconds = 0;                            // wall time of the whole loop
  std::map<std::string, double> stage_seconds;   // pose, mesh, colour, write (+ render)
  std::vector<fs::path> meshes;
  fs::path avatar;                               // the avatar's folder (animate.json)
};

// Vertex colours by K-NN inverse-distance aggregation of per-point colours [N,3] (0..1) at the
// mesh vertices [V,3]; d = 0 takes the coincident point's colour.
MatX3u8 aggregate_vertex_colors(const MatX3f& vertices, const MatX3f& points, const MatX3f& point_colors, int k);

// Points whose small pieces apart from the main surface are strays (AnimateOptions::drop_strays):
// garment points, and body points off the hands. A piece that a hand point supports stays: the
// sparse finger points can detach a real fingertip. [N] 1 = candidate.
std::vector<uint8_t> stray_candidates(const PosedComposite& posed);

// Poses, meshes and colours one frame.
Mesh animate_frame(const CompositeAvatar& avatar, const body::SmplxModel& model, const body::SmplxParams& params,
                   const AnimateOptions& options, std::map<std::string, double>* stage_seconds = nullptr,
                   PosedComposite* posed = nullptr);

// The avatar's template pose (the frame it was trained from, translation removed): B = 1 params.
body::SmplxParams template_params(const CompositeAvatar& avatar, const body::SmplxModel& model);

// The avatar at frame `frame` of `motion` (a motion source, load_motion; empty: its template
// pose) as a mesh with vertex colours (animate_frame), or with labelled_points its posed points
// with their part labels and no faces. model_path empty: the model it was trained with.
Mesh posed_avatar_mesh(const fs::path& avatar_dir, const fs::path& model_path, const fs::path& motion, int frame,
                       bool labelled_points);

// Writes out/<frame name>.<format> per frame (names with '/' become '_'), out/animate.json, and
// with options.render a PNG per frame and out/contact_sheet.png; the last file written is out/DONE.
// With options.shards > 1 only the block's meshes and PNGs.
AnimateReport animate(const CompositeAvatar& avatar, const body::SmplxModel& model,
                      const std::vector<MotionFrame>& frames, const fs::path& out, const AnimateOptions& options);

// What animate writes after the frames: the contact sheet (from the frames' PNGs when
// options.render), animate.json with `report`, then DONE.
void finish_animation(const std::vector<MotionFrame>& frames, const fs::path& out, const AnimateOptions& options,
                      const AnimateReport& report);

}  // namespace spa::pipeline
