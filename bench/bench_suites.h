// `spa bench SUITE`: each suite times a hot path against a reference in the same process and
// prints a markdown table with ratios (paste into docs/BENCHMARKS.md with the command line).
#pragma once
#include <string>
#include <vector>

namespace spa::bench {

using Args = std::vector<std::string>;

int bench_body(const Args& args);     // SMPL-X forward pass vs the numpy reference (issue #2)
int bench_data(const Args& args);     // frame loading and oriented point sampling (issue #3)
int bench_kernels(const Args& args);  // KNN, Chamfer, EMD, network steps (issue #4)
int bench_mesh(const Args& args);     // our mesher vs Open3D screened Poisson (issue #7)
int bench_animate(const Args& args);  // frames per second of spa animate (issue #6)
int bench_paper(const Args& args);    // the paper's Tables 2 and 3 on synthetic subjects (issue #8)
int bench_startup(const Args& args);  // whole-process start-up, model loading and posing (issue #23)
int bench_dist(const Args& args);     // data-parallel training steps on 1..N ranks (issue #17)

}  // namespace spa::bench
