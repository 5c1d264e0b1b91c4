#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_demo(const Args& args) { return not_built("demo", 8); }

}  // namespace spa::cli
