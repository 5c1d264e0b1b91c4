// A tiny synthetic body model (3,000 vertices) and subject (one train and one test take of
// 4 + 2 frames, 6,000-face scans) for the train tests; building them takes a few seconds.
#pragma once
#include <string>

#include "spa/body/smplx_model.h"
#include "spa/io/npz.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "test_util.h"

namespace spa::train {

struct TinyWorld {
  test::TempDir dir;
  fs::path model_path, subject;
  body::SmplxModel model;
  TinyWorld(const std::string& name, const std::string& preset) : dir(name) {
    synth::SyntheticModelOptions mo;
    mo.target_vertices = 3000;
    model_path = dir / "model.npz";
    io::write_npz(model_path, synth::make_synthetic_model(mo));
    model = body::SmplxModel::load(model_path);
    subject = dir / "subject";
    synth::SubjectOptions so;
    so.preset = preset;
    so.train_takes = 1;
    so.test_takes = 1;
    so.frames = 4;
    so.test_frames = 2;
    so.faces = 6000;
    so.atlas_size = 256;
    synth::make_subject(model, model_path, subject, so);
  }
};

}  // namespace spa::train
