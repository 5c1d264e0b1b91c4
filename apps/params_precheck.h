// Input checks the LibTorch-free `spa` front makes before it hands a command to spa-cli, so a
// malformed file is rejected in milliseconds and a few megabytes instead of after LibTorch's
// start-up and a body model's load (issue #22: a 201-byte pickle must not cost seconds).
#pragma once

namespace spa::front {

// For `pose`: reads a `--params FILE.pkl` with the budgeted pickle reader. Returns 0 when there is
// nothing to check or the file parses; otherwise prints "spa pose: error: ..." and returns 1.
int precheck_params(int argc, char** argv);

}  // namespace spa::front
