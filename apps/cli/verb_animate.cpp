#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_animate(const Args& args) { return not_built("animate", 6); }

}  // namespace spa::cli
