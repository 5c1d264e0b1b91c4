#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_render(const Args& args) { return not_built("render", 6); }

}  // namespace spa::cli
