// Synthetic scan subjects in the X-Humans layout (docs/METHOD.md section 11), made from a body model
// file: `spa make-subject`. The loaders read them with the same code as the real data set.
#pragma once
#include <cstdint>
#include <string>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"

namespace spa::synth {

struct SubjectOptions {
  // "clothed" (shirt, trousers, shoes), "clothed-loose" (shirt, skirt, hair, shoes) or
  // "minimal" (the posed body itself, GRAB-like; also writes amass/<split>/<take>_stageii.npz).
  std::string preset = "clothed";
  uint64_t seed = 0;
  int train_takes = 2, test_takes = 1;
  int frames = 24;          // per train take
  int test_frames = 12;     // per test take
  int64_t faces = 30000;    // scan resolution: the body mesh is refined up to this (0 = model's)
  int atlas_size = 1024;    // minimum texture atlas size (grows with the face count)
  double noise_mm = 0;      // Gaussian scanner noise along the normals (standard deviation)
  int holes = 0;            // small holes (3 cm discs) cut per scan, away from hands and face
  bool capture = false;     // real-capture artefacts: faces no camera of a 48-camera rig sees are cut
                            // (under the arms, soles; the skirt's inside is kept), `debris` floating
                            // triangles and non-manifold fins, vertices duplicated along texture-chart
                            // seams, and a vertex / face order unrelated to the body's
  int debris = 30;          // with capture: floating triangles and as many fins per scan
  double fps = 30;
  double pose_amplitude = 1.0;
  double fold_scale = 1.0;  // pose-dependent garment folds and skirt pleats (0 = none: every frame is
                            // the canonical clothed surface skinned, a control for pose-dependent detail)
  std::string formats = "pkl,ply";  // any of pkl, ply, obj (meshes_obj: OBJ + MTL + JPEG atlas)
  std::string gender = "neutral";
  double shape_scale = 1.0;  // spread of the random subject betas
};

// Writes the subject under `out`: gender.txt, mean_shape_smplx.npy, {train,test}/TakeK/...,
// gt/canonical_scan.ply (+ gt/README.txt), subject.json (the options and the model path).
void make_subject(const body::SmplxModel& model, const fs::path& model_path, const fs::path& out,
                  const SubjectOptions& options);

}  // namespace spa::synth
