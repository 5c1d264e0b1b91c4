// Where this process sits in a data-parallel run (issue #17), read from the environment with the
// names people already use: torchrun's RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT,
// or, under Slurm, SLURM_PROCID / SLURM_NTASKS / SLURM_LOCALID (the master still from
// MASTER_ADDR / MASTER_PORT, which an sbatch script exports).
//
// The rendezvous: c10d's TCPStore, which rank 0 serves on MASTER_PORT without authentication (and
// in LibTorch 1.13 on every interface, whatever MASTER_ADDR says), or, when SPA_RENDEZVOUS_FILE is
// set, c10d's FileStore on that file: no socket, reachable only by whoever can open the file.
// `spa launch` uses the second, on a file in a folder of mode 0700 that it makes and removes.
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
  // SPA_RENDEZVOUS_FILE: when set, the ranks (all on this machine) meet in a FileStore on this
  // file instead of a TCPStore, and MASTER_ADDR / MASTER_PORT are not used.
  std::string rendezvous_file;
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
