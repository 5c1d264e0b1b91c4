#include "spa/dist/dist_env.h"

#include <cerrno>
#include <cstdlib>

#include "spa/core/error.h"

namespace spa::dist {
namespace {

// A whole number in [lo, hi] or a clear error naming the variable.
int parse_int(const std::string& name, const std::string& value, int lo, int hi, const std::string& expected) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(value.c_str(), &end, 10);
  SPA_CHECK(!value.empty() && end && *end == '\0' && errno == 0, "{}='{}' is not a whole number (expected {})", name,
            value, expected);
  SPA_CHECK(v >= lo && v <= hi, "{}={} is out of range (expected {})", name, v, expected);
  return static_cast<int>(v);
}

}  // namespace

EnvLookup process_env() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    return v ? std::optional<std::string>(v) : std::nullopt;
  };
}

std::optional<DistEnv> read_dist_env(const EnvLookup& env, bool required) {
  DistEnv d;
  const auto rank = env("RANK"), world = env("WORLD_SIZE");
  std::string rank_name = "RANK", world_name = "WORLD_SIZE", local_name = "LOCAL_RANK";
  std::optional<std::string> local = env("LOCAL_RANK");
  std::optional<std::string> r = rank, w = world;
  if (rank || world) {
    d.source = "torchrun";
    SPA_CHECK(rank && world, "{} is set but {} is not: set both (the rank of this process and the number of ranks)",
              rank ? "RANK" : "WORLD_SIZE", rank ? "WORLD_SIZE" : "RANK");
  } else if (required && env("SLURM_PROCID") && env("SLURM_NTASKS")) {
    d.source = "slurm";
    rank_name = "SLURM_PROCID";
    world_name = "SLURM_NTASKS";
    local_name = "SLURM_LOCALID";
    r = env("SLURM_PROCID");
    w = env("SLURM_NTASKS");
    local = env("SLURM_LOCALID");
  } else if (required) {
    SPA_THROW("--dist: no process group in the environment: set RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT "
              "(torchrun's names, or use `spa launch`), or run under srun (SLURM_PROCID / SLURM_NTASKS)");
  } else {
    return std::nullopt;
  }
  d.world_size = parse_int(world_name, *w, 1, 1 << 20, "the number of ranks, at least 1");
  d.rank = parse_int(rank_name, *r, 0, d.world_size - 1,
                     fmt::format("0..{} for {}={}", d.world_size - 1, world_name, d.world_size));
  d.local_rank = local ? parse_int(local_name, *local, 0, 1 << 20, "this rank's index on its machine, at least 0") : 0;
  if (d.world_size == 1) return d;  // a group of one needs no master
  if (const auto file = env("SPA_RENDEZVOUS_FILE")) {
    SPA_CHECK(!file->empty(), "SPA_RENDEZVOUS_FILE is set but empty (expected the path of a new file in a folder "
              "only you can write, shared by the ranks on this machine; or unset it to use MASTER_ADDR / MASTER_PORT)");
    d.rendezvous_file = *file;
    d.master_addr = "127.0.0.1";  // a file store joins only ranks of this machine: gloo's pairs stay on loopback
    return d;
  }
  const auto addr = env("MASTER_ADDR");
  SPA_CHECK(addr && !addr->empty(), "MASTER_ADDR is not set (expected the host name or address of the machine "
            "running rank 0, e.g. 127.0.0.1 on one machine)");
  d.master_addr = *addr;
  if (const auto port = env("MASTER_PORT")) d.master_port = parse_int("MASTER_PORT", *port, 1, 65535, "a TCP port, 1..65535");
  return d;
}

}  // namespace spa::dist
