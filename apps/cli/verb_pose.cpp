#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_pose(const Args& args) { return not_built("pose", 2); }

}  // namespace spa::cli
