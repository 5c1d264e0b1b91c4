// EmdOptions from a JSON object (the training config's "emd" key, `spa bench kernels --emd`):
// unknown keys are an error that lists the valid ones.
#pragma once
#include "spa/core/json.h"
#include "spa/geometry/emd.h"

namespace spa::geometry {

EmdOptions emd_options_from_json(const Json& j, EmdOptions defaults = {});

}  // namespace spa::geometry
