// ProcessGroupGloo.hpp compiles its contents only with USE_C10D_GLOO (LibTorch's CMake flags set
// it); the gloo headers come from libgloo-dev, the symbols from libtorch_cpu.
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif
#include "spa/dist/process_group.h"

#include <sys/stat.h>
#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <future>
#include <mutex>
#include <thread>

#include "spa/core/error.h"
#include "spa/core/log.h"

namespace spa::dist {
namespace {

using Ms = std::chrono::milliseconds;

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

// c10d's messages carry a C++ stack on later lines; the first line is the one that matters.
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string rank_list(const std::vector<int>& ranks) {
  std::string out;
  for (int r : ranks) out += (out.empty() ? "" : ", ") + std::to_string(r);
  return (ranks.size() == 1 ? "rank " : "ranks ") + out;
}

double seconds(Ms t) { return static_cast<double>(t.count()) / 1000.0; }

bool is_loopback(const std::string& addr) { return addr == "127.0.0.1" || addr == "localhost" || addr == "::1"; }

// A file store's folder must be writable by this user only: in a shared folder (/tmp) another
// user could create the file first, or replace it, and join or steer the group.
void check_private_folder(const std::string& file) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::absolute(fs::path(file)).parent_path();
  struct stat st{};
  SPA_CHECK(::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode), "SPA_RENDEZVOUS_FILE={}: its folder {} does not "
            "exist ({}): make a private folder first (mktemp -d)", file, dir.string(), std::strerror(errno));
  SPA_CHECK(st.st_uid == ::geteuid() && (st.st_mode & (S_IWGRP | S_IWOTH)) == 0, "SPA_RENDEZVOUS_FILE={}: its folder "
            "{} is {} (mode {:o}): other users could create or replace the rendezvous file; put it in a folder only "
            "you can write (mktemp -d makes one)", file, dir.string(),
            st.st_uid == ::geteuid() ? "writable by other users" : "owned by another user", st.st_mode & 07777);
}

// c10d's TCPStore has no authentication, and LibTorch 1.13 binds its port on every interface
// (MASTER_ADDR only tells the other ranks where to connect). Said once, by rank 0, which opens it.
void warn_open_port(int port) {
  static std::once_flag once;
  std::call_once(once, [port] {
    log::warn("the rendezvous port {} (c10d TCPStore, served by rank 0) accepts unauthenticated connections from "
              "any host that can reach this machine: run multi-machine groups on a private network or firewall the "
              "port; on one machine use `spa launch`, which meets through a private file instead", port);
  });
}

}  // namespace

struct ProcessGroup::Impl {
  DistEnv env;
  c10::intrusive_ptr<c10d::Store> store;  // a TCPStore, or a FileStore (SPA_RENDEZVOUS_FILE)
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

ProcessGroup::ProcessGroup() : impl_(std::make_unique<Impl>()) {}

ProcessGroup::~ProcessGroup() {
  // After a failed collective gloo's threads may still wait on the dead peer: leak the group
  // rather than join them in its destructor (the process is about to exit anyway).
  if (impl_ && impl_->pg && seq_ < 0) impl_->pg.release();
}

std::shared_ptr<ProcessGroup> ProcessGroup::single() { return std::shared_ptr<ProcessGroup>(new ProcessGroup()); }

std::shared_ptr<ProcessGroup> ProcessGroup::join(const DistEnv& env, Ms timeout) {
  std::shared_ptr<ProcessGroup> g(new ProcessGroup());
  g->rank_ = env.rank;
  g->size_ = env.world_size;
  g->timeout_ = timeout;
  g->impl_->env = env;
  if (env.world_size == 1) return g;
  const bool file = !env.rendezvous_file.empty();
  // Where the group meets, and what every rank must agree on, for the errors below.
  const std::string master = file ? fmt::format("the file store {}", env.rendezvous_file)
                                  : fmt::format("{}:{}", env.master_addr, env.master_port);
  const std::string same = file ? "SPA_RENDEZVOUS_FILE" : "MASTER_ADDR, MASTER_PORT";

  if (file) {
    check_private_folder(env.rendezvous_file);
    try {
      g->impl_->store = c10::make_intrusive<c10d::FileStore>(env.rendezvous_file, env.world_size);
    } catch (const std::exception& e) {
      SPA_THROW("rank {} cannot open {}: {}", env.rank, master, first_line(e.what()));
    }
    g->impl_->store->setTimeout(timeout);
  } else {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(env.master_port);
    so.isServer = env.rank == 0;
    so.numWorkers = env.world_size;
    so.waitWorkers = false;  // we wait below, and can then say which ranks are missing
    so.timeout = timeout;
    try {
      g->impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
    } catch (const std::exception& e) {
      const std::string m = e.what();
      if (env.rank == 0 && contains(m, "in use"))
        SPA_THROW("MASTER_PORT {} is in use on this machine (rank 0 serves the rendezvous there): choose another "
                  "port or stop the process that holds it", env.master_port);
      if (env.rank != 0 && (contains(m, "timed out") || contains(m, "refused")))
        SPA_THROW("rank {} cannot reach the master at {} within {} s: is rank 0 running there, and are MASTER_ADDR "
                  "and MASTER_PORT the same on every rank?", env.rank, master, seconds(timeout));
      SPA_THROW("rank {} cannot join the group at {}: {}", env.rank, master, first_line(m));
    }
    if (env.rank == 0) warn_open_port(env.master_port);
  }
  auto& store = *g->impl_->store;
  // Each rank announces itself with its WORLD_SIZE: a duplicated RANK or mismatched sizes are
  // caught here, not as a hang inside gloo's rendezvous.
  const std::string me = fmt::format("spa/join/{}", env.rank);
  SPA_CHECK(store.add(me, 1) == 1, "RANK {} is used by two processes in the group at {}: give each process its own "
            "RANK in 0..{}{}", env.rank, master, env.world_size - 1,
            file ? " (or the file is left from an earlier run: use a new one)" : "");
  const std::string world = std::to_string(env.world_size);
  store.set(me + "/world", std::vector<uint8_t>(world.begin(), world.end()));
  std::vector<std::string> keys;
  for (int r = 0; r < env.world_size; ++r) keys.push_back(fmt::format("spa/join/{}/world", r));
  try {
    store.wait(keys, timeout);
  } catch (const std::exception&) {
    std::vector<int> missing;
    try {
      for (int r = 0; r < env.world_size; ++r)
        if (!store.check({keys[r]})) missing.push_back(r);
    } catch (const std::exception&) {
      SPA_THROW("rank {}: {} went away while the group was forming (rank 0 failed: see its output)", env.rank,
                file ? master : "the master at " + master);
    }
    SPA_THROW("{} did not join the group at {} within {} s (WORLD_SIZE={}): start every rank with the same "
              "{} and WORLD_SIZE", rank_list(missing), master, seconds(timeout), env.world_size, same);
  }
  for (int r = 0; r < env.world_size; ++r) {
    const auto v = store.get(keys[r]);
    const std::string w(v.begin(), v.end());
    SPA_CHECK(w == std::to_string(env.world_size), "rank {} was started with WORLD_SIZE={}, rank {} with {}: every "
              "rank needs the same WORLD_SIZE", r, w, env.rank, env.world_size);
  }

  auto opts = c10d::ProcessGroupGloo::Options::create(timeout);
  // The interface gloo's pairs use: loopback for a file store (one machine by construction),
  // else GLOO_SOCKET_IFNAME as torch does, loopback for a local run, else the address this
  // host's name resolves to.
  if (file)
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
  else if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
  else if (is_loopback(env.master_addr))
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
  else
    opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
  opts->threads = 1;  // one collective at a time: the trainer has nothing to overlap
  try {
    g->impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(g->impl_->store, env.rank, env.world_size, opts);
  } catch (const std::exception& e) {
    SPA_THROW("rank {}: cannot connect to the other ranks of the group at {}: {}", env.rank, master, first_line(e.what()));
  }
  g->barrier("joining the group");
  return g;
}

void ProcessGroup::fail(const std::string& what, const std::exception& e) {
  const std::string cause = first_line(e.what());
  seq_ = -1;  // the destructor must not join gloo's threads now
  // Who is still there: every live rank that failed reports on the store, then waits a little
  // for the others; the ranks that did not report are the ones that died or hang. The store
  // lives in rank 0, so if rank 0 is gone the store calls fail, and if it hangs they never return:
  // the search runs on its own thread, with a deadline.
  const Ms grace = std::min<Ms>(timeout_, Ms(3000));
  auto store = impl_->store;
  const int rank = rank_, size = size_;
  auto task = std::make_shared<std::packaged_task<std::vector<int>()>>([store, rank, size, grace] {
    store->setTimeout(grace);
    store->set(fmt::format("spa/fault/{}", rank), std::vector<uint8_t>{1});
    std::vector<int> silent;
    const auto until = std::chrono::steady_clock::now() + grace;
    do {
      silent.clear();
      for (int r = 0; r < size; ++r)
        if (r != rank && !store->check({fmt::format("spa/fault/{}", r)})) silent.push_back(r);
      if (silent.empty()) break;
      std::this_thread::sleep_for(Ms(100));
    } while (std::chrono::steady_clock::now() < until);
    return silent;
  });
  auto result = task->get_future();
  std::thread([task] { (*task)(); }).detach();
  std::string who;
  if (result.wait_for(grace + Ms(2000)) != std::future_status::ready) {
    who = "rank 0 (it serves the store and does not answer)";
  } else {
    try {
      const auto silent = result.get();
      who = silent.empty() ? "a rank" : rank_list(silent);
    } catch (const std::exception&) {
      who = "rank 0 (its store is gone)";
    }
  }
  const bool timed_out = contains(cause, "imed out") || contains(cause, "imeout");
  SPA_THROW("{}: {} {} (rank {} of {} stops here; c10d: {})", what, who,
            timed_out ? fmt::format("did not take part within the {} s timeout (hung, or slower than "
                                    "--dist-timeout allows)", seconds(timeout_))
                      : "died (its connection closed); see its own output for why",
            rank_, size_, cause);
}

void ProcessGroup::allreduce_sum(torch::Tensor& t, const std::string& what) {
  if (size_ == 1) return;
  SPA_CHECK(t.is_contiguous() && t.device().is_cpu(), "allreduce '{}': expected a contiguous CPU tensor", what);
  ++seq_;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    std::vector<at::Tensor> v{t};
    impl_->pg->allreduce(v, c10d::AllreduceOptions{})->wait();
  } catch (const std::exception& e) {
    fail(what, e);
  }
  ++traffic_.calls;
  traffic_.bytes += t.numel() * static_cast<int64_t>(t.element_size());
  traffic_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void ProcessGroup::broadcast(torch::Tensor& t, int root, const std::string& what) {
  if (size_ == 1) return;
  SPA_CHECK(t.is_contiguous() && t.device().is_cpu(), "broadcast '{}': expected a contiguous CPU tensor", what);
  ++seq_;
  try {
    std::vector<at::Tensor> v{t};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    impl_->pg->broadcast(v, o)->wait();
  } catch (const std::exception& e) {
    fail(what, e);
  }
}

void ProcessGroup::broadcast_bytes(std::string& bytes, int root, const std::string& what) {
  if (size_ == 1) return;
  auto n = torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kInt64);
  broadcast(n, root, what + " (size)");
  const int64_t len = n.item<int64_t>();
  auto buf = torch::empty({std::max<int64_t>(len, 1)}, torch::kUInt8);
  if (rank_ == root && len > 0) std::memcpy(buf.data_ptr(), bytes.data(), static_cast<size_t>(len));
  broadcast(buf, root, what);
  bytes.assign(reinterpret_cast<const char*>(buf.data_ptr()), static_cast<size_t>(len));
}

void ProcessGroup::barrier(const std::string& what) {
  // An all-reduce of one number: gloo's barrier would do, but this one names the rank on failure
  // through the same path as every other collective.
  auto one = torch::ones({1}, torch::kFloat32);
  allreduce_sum(one, what);
}

}  // namespace spa::dist
