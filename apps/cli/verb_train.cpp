#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_train(const Args& args) { return not_built("train", 5); }

}  // namespace spa::cli
