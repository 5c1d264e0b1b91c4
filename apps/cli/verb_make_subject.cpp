#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_make_subject(const Args& args) { return not_built("make-subject", 3); }

}  // namespace spa::cli
