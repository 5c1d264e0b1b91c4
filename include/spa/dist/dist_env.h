// Where this process sits in a data-parallel run (issue #17), read from the environment with the
// names people already use: torchrun's RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT,
// or, under Slurm, SLURM_PROCID / SLURM_NTASKS / SLURM_LOCALID (the master still from
// MASTER_ADDR / MASTER_PORT, which an sbatch script exports).
#pragma once
#include <functional>
#include <optional>
#include <string>

namespace spa::dist {

struct DistEnv {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr;  // host of rank 0, which serves the rendezvous store
  int master_port = 29500;  // torch's default when MASTER_PORT is unset
  std::string source;       // "torchrun" or "slurm": which variables gave rank and size
};

// Looks a variable up; nullopt when unset.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;
EnvLookup process_env();

// torchrun's variables win whenever RANK or WORLD_SIZE is set. Slurm's are used only when
// `required` (--dist): Slurm sets them for every job, also for ones that are not meant to join.
// Returns nullopt when nothing asks for a group (not required, no RANK / WORLD_SIZE). Throws
// spa::Error naming the variable, its value and what is expected for a bad or missing value.
std::optional<DistEnv> read_dist_env(const EnvLookup& env, bool required);

}  // namespace spa::dist
