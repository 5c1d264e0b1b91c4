#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_make_body_model(const Args& args) { return not_built("make-body-model", 2); }

}  // namespace spa::cli
