// The verbs the LibTorch-free `spa` front runs itself (issue #23): `model-info`, and `pose` of
// one params file, on the Eigen model (spa/body/smplx_eigen.h). Anything else they see (a
// sequence, options they do not take, a usage error) they leave to spa-cli.
#pragma once

namespace spa::front {

// The exit code when the front ran the command, or -1: exec spa-cli. SPA_FRONT_EXEC=1 in the
// environment always gives -1 (for tests comparing the two programs).
int run_in_front(int argc, char** argv);

}  // namespace spa::front
