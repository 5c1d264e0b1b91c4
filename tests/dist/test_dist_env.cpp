// DistEnv: torchrun's and Slurm's variables give rank and size; bad or missing values are one
// error naming the variable, its value and what is expected; SPA_RENDEZVOUS_FILE replaces the master.
#include <gtest/gtest.h>

#include <map>

#include "spa/core/error.h"
#include "spa/dist/dist_env.h"

namespace spa::dist {
namespace {

EnvLookup env_of(std::map<std::string, std::string> m) {
  return [m](const std::string& k) -> std::optional<std::string> {
    auto it = m.find(k);
    return it == m.end() ? std::nullopt : std::optional<std::string>(it->second);
  };
}

std::string error_of(const std::map<std::string, std::string>& m, bool required = false) {
  try {
    read_dist_env(env_of(m), required);
  } catch (const spa::Error& e) {
    return e.what();
  }
  return "";
}

TEST(DistEnv, TorchrunVariables) {
  const auto d = read_dist_env(env_of({{"RANK", "1"}, {"WORLD_SIZE", "4"}, {"LOCAL_RANK", "1"},
                                       {"MASTER_ADDR", "10.0.0.2"}, {"MASTER_PORT", "29555"}}), false);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->rank, 1);
  EXPECT_EQ(d->world_size, 4);
  EXPECT_EQ(d->local_rank, 1);
  EXPECT_EQ(d->master_addr, "10.0.0.2");
  EXPECT_EQ(d->master_port, 29555);
  EXPECT_EQ(d->source, "torchrun");
}

TEST(DistEnv, SlurmOnlyWithDist) {
  const std::map<std::string, std::string> slurm{{"SLURM_PROCID", "2"}, {"SLURM_NTASKS", "3"}, {"SLURM_LOCALID", "0"},
                                                 {"MASTER_ADDR", "node01"}};
  EXPECT_FALSE(read_dist_env(env_of(slurm), false)) << "every Slurm job has these: only --dist may join";
  const auto d = read_dist_env(env_of(slurm), true);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->rank, 2);
  EXPECT_EQ(d->world_size, 3);
  EXPECT_EQ(d->master_port, 29500);
  EXPECT_EQ(d->source, "slurm");
}

TEST(DistEnv, NothingSetIsOneProcessUnlessRequired) {
  EXPECT_FALSE(read_dist_env(env_of({}), false));
  EXPECT_NE(error_of({}, true).find("set RANK, WORLD_SIZE"), std::string::npos) << error_of({}, true);
  const auto one = read_dist_env(env_of({{"RANK", "0"}, {"WORLD_SIZE", "1"}}), false);
  ASSERT_TRUE(one);
  EXPECT_EQ(one->world_size, 1);  // no master needed for a group of one
}

TEST(DistEnv, BadValuesNameTheVariable) {
  const std::map<std::string, std::string> ok{{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "127.0.0.1"}};
  auto with = [&](const std::string& k, const std::string& v) {
    auto m = ok;
    m[k] = v;
    return error_of(m);
  };
  EXPECT_EQ(error_of(ok), "");
  EXPECT_NE(with("WORLD_SIZE", "two").find("WORLD_SIZE='two' is not a whole number"), std::string::npos);
  EXPECT_NE(with("WORLD_SIZE", "0").find("WORLD_SIZE=0 is out of range (expected the number of ranks, at least 1)"),
            std::string::npos);
  EXPECT_NE(with("RANK", "2").find("RANK=2 is out of range (expected 0..1 for WORLD_SIZE=2)"), std::string::npos)
      << with("RANK", "2");
  EXPECT_NE(with("RANK", "-1").find("RANK=-1 is out of range"), std::string::npos);
  EXPECT_NE(with("MASTER_PORT", "70000").find("MASTER_PORT=70000 is out of range"), std::string::npos);
  EXPECT_NE(with("MASTER_PORT", "http").find("MASTER_PORT='http'"), std::string::npos);
  EXPECT_NE(with("MASTER_ADDR", "").find("MASTER_ADDR is not set"), std::string::npos);
  EXPECT_NE(error_of({{"RANK", "0"}}).find("RANK is set but WORLD_SIZE is not"), std::string::npos);
}

TEST(DistEnv, RendezvousFileNeedsNoMaster) {
  const auto d = read_dist_env(env_of({{"RANK", "1"}, {"WORLD_SIZE", "2"}, {"SPA_RENDEZVOUS_FILE", "/run/x/store"},
                                       {"MASTER_ADDR", "10.0.0.2"}, {"MASTER_PORT", "29555"}}), false);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->rendezvous_file, "/run/x/store");
  EXPECT_EQ(d->master_addr, "127.0.0.1") << "a file store joins ranks of one machine: gloo stays on loopback";
  const std::map<std::string, std::string> none{{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"SPA_RENDEZVOUS_FILE", ""}};
  EXPECT_NE(error_of(none).find("SPA_RENDEZVOUS_FILE is set but empty"), std::string::npos) << error_of(none);
  const auto tcp = read_dist_env(env_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "127.0.0.1"}}), false);
  ASSERT_TRUE(tcp);
  EXPECT_EQ(tcp->rendezvous_file, "");
}

}  // namespace
}  // namespace spa::dist
