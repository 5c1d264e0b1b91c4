#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_compose(const Args& args) { return not_built("compose", 6); }

}  // namespace spa::cli
