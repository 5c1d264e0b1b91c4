// Shared by the data tests: one low-resolution synthetic body model and tiny subjects, built
// once per test process (each a few seconds).
#pragma once
#include <memory>

#include "spa/body/smplx_model.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "test_util.h"

namespace spa::data::test {

inline const body::SmplxModel& tiny_model() {
  static const body::SmplxModel model = [] {
    synth::SyntheticModelOptions o;
    o.target_vertices = 3000;
    return body::SmplxModel::from_npz(synth::make_synthetic_model(o), "synthetic(3000)");
  }();
  return model;
}

// The options of tiny_subject: 1 train take x 2 frames and 1 test take x 1 frame.
inline synth::SubjectOptions tiny_subject_options(const std::string& preset) {
  synth::SubjectOptions o;
  o.preset = preset;
  o.seed = 3;
  o.train_takes = 1;
  o.test_takes = 1;
  o.frames = 2;
  o.test_frames = 1;
  o.faces = 12000;
  o.atlas_size = 256;
  o.formats = "pkl,ply,obj";
  return o;
}

inline const fs::path& tiny_subject(const std::string& preset) {
  static std::map<std::string, std::unique_ptr<spa::test::TempDir>> dirs;
  auto& d = dirs[preset];
  if (!d) {
    d = std::make_unique<spa::test::TempDir>("spa_subject_" + preset);
    synth::make_subject(tiny_model(), "synthetic(3000)", d->path() / "subject", tiny_subject_options(preset));
  }
  static std::map<std::string, fs::path> roots;
  return roots[preset] = d->path() / "subject";
}

}  // namespace spa::data::test
