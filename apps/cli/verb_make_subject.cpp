// `spa make-subject`: a synthetic scan subject in the X-Humans layout (docs/METHOD.md section 11).
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/fs.h"
#include "spa/synth/synthetic_subject.h"

namespace spa::cli {

int verb_make_subject(const Args& args) {
  CLI::App app{"Writes a synthetic scan subject in the X-Humans layout (gender.txt, mean_shape_smplx.npy, "
               "train/ and test/ takes with meshes_pkl, meshes_ply, SMPLX fits; gt/ ground truth)",
               "spa make-subject"};
  std::string model_path, out;
  synth::SubjectOptions o;
  CommonOptions common;
  app.add_option("--model", model_path, "SMPL-X model file (.npz or .pkl), e.g. from spa make-body-model")->required();
  bool force = false;
  app.add_option("--out", out, "output subject folder: a new or empty folder")->required();
  app.add_flag("--force", force,
               "replace OUT if it is an earlier spa make-subject output (a folder with subject.json): the whole "
               "folder; any other non-empty folder (a real X-Humans subject, say) is still refused");
  app.add_option("--preset", o.preset,
                 "clothed (shirt, trousers, shoes), clothed-loose (shirt, skirt, hair) or minimal (the posed body, "
                 "GRAB-like; also writes amass/ npz sequences)")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "random seed (shape, colours, poses)")->capture_default_str();
  app.add_option("--train-takes", o.train_takes, "training takes")->capture_default_str();
  app.add_option("--test-takes", o.test_takes, "test takes (poses not seen in training)")->capture_default_str();
  app.add_option("--frames", o.frames, "frames per training take")->capture_default_str();
  app.add_option("--test-frames", o.test_frames, "frames per test take")->capture_default_str();
  app.add_option("--faces", o.faces, "scan faces for the clothed presets (100000 for benchmarks; 0 = model's)")
      ->capture_default_str();
  app.add_option("--atlas", o.atlas_size, "minimum texture atlas size in texels")->capture_default_str();
  app.add_option("--noise", o.noise_mm, "scanner noise along the normals, standard deviation in mm")->capture_default_str();
  app.add_option("--holes", o.holes, "small holes (3 cm) per scan")->capture_default_str();
  app.add_flag("--capture", o.capture,
               "real-capture scans: occlusion holes (48-camera rig), debris, non-manifold fins, chart seams, "
               "shuffled vertex order");
  app.add_option("--debris", o.debris, "with --capture: floating triangles and fins per scan")->capture_default_str();
  app.add_option("--formats", o.formats, "mesh folders to write: any of pkl, ply, obj")->capture_default_str();
  app.add_option("--gender", o.gender, "written to gender.txt")->capture_default_str();
  app.add_option("--amplitude", o.pose_amplitude, "scale of the motion (0 = relaxed A-pose)")->capture_default_str();
  app.add_option("--folds", o.fold_scale, "scale of the pose-dependent garment folds and skirt pleats (0 = none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  const std::vector<std::string> own = {"subject.json"};
  const bool replace = require_new_or_empty_output_dir(out, force, "spa make-subject", own);
  const body::SmplxModel model = body::SmplxModel::load(model_path);
  if (replace) remove_output_dir(out, "spa make-subject", own);
  synth::make_subject(model, model_path, out, o);
  return 0;
}

}  // namespace spa::cli
