#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_eval(const Args& args) { return not_built("eval", 8); }

}  // namespace spa::cli
