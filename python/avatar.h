// spa.Avatar's state, shared with evaluate() and train(): a plain or composed avatar and the body
// model it was checked against (shared, so composing or re-loading does not load it again).
#pragma once
#include <memory>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/pipeline/composite_avatar.h"

namespace spa::python {

struct Avatar {
  pipeline::CompositeAvatar avatar;
  std::shared_ptr<const body::SmplxModel> model;
  fs::path model_path;
  fs::path temporary;  // a folder this object owns (compose without out=): removed with it

  Avatar() = default;
  Avatar(const Avatar&) = delete;
  Avatar& operator=(const Avatar&) = delete;
  ~Avatar();
};

}  // namespace spa::python
