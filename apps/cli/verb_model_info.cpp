#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_model_info(const Args& args) { return not_built("model-info", 2); }

}  // namespace spa::cli
