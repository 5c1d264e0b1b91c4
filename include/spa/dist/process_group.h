// A data-parallel process group (issue #17): c10d's ProcessGroupGloo over a TCPStore that rank 0
// serves at MASTER_ADDR:MASTER_PORT, or over a FileStore when SPA_RENDEZVOUS_FILE is set (one
// machine, as `spa launch` runs it; dist_env.h), with errors that say what went wrong in one
// line: a bad port, an unreachable master, ranks that never joined, and in every collective the
// rank that died or hung (the others throw within the timeout instead of waiting forever).
// A group of one (WORLD_SIZE=1 or no group at all) makes every collective a no-op.
#pragma once
#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "spa/dist/dist_env.h"

namespace spa::dist {

constexpr std::chrono::seconds kDefaultTimeout{300};  // 5 minutes, torch's own default

class ProcessGroup {
 public:
  // Joins (rank 0 serves the TCPStore; a file store's folder must be writable by this user
  // only) and waits for every rank, at most `timeout`; the same timeout bounds every later
  // collective. Rank 0 warns once that a TCPStore's port takes unauthenticated connections.
  static std::shared_ptr<ProcessGroup> join(const DistEnv& env, std::chrono::milliseconds timeout = kDefaultTimeout);
  // A group of one: no store, no sockets.
  static std::shared_ptr<ProcessGroup> single();
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool lead() const { return rank_ == 0; }  // the rank that writes outputs
  std::chrono::milliseconds timeout() const { return timeout_; }

  // In place; contiguous CPU tensors of one dtype. `what` names the collective in errors
  // ("geometry step 12"). Gloo's ring gives every rank the same bits.
  void allreduce_sum(torch::Tensor& t, const std::string& what);
  // Root's values into `t` on every rank (same shape and dtype everywhere).
  void broadcast(torch::Tensor& t, int root, const std::string& what);
  // Root's bytes (any length) on every rank.
  void broadcast_bytes(std::string& bytes, int root, const std::string& what);
  void barrier(const std::string& what);

  // What this rank's all-reduces cost so far: calls, bytes of its buffers, and seconds inside
  // them (the transfer plus the wait for the slowest rank), for logs and `spa bench dist`.
  struct Traffic {
    int64_t calls = 0, bytes = 0;
    double seconds = 0;
  };
  const Traffic& allreduce_traffic() const { return traffic_; }

 private:
  struct Impl;
  ProcessGroup();
  // Finds which ranks stopped answering and throws spa::Error naming them.
  [[noreturn]] void fail(const std::string& what, const std::exception& e);
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, size_ = 1;
  std::chrono::milliseconds timeout_{kDefaultTimeout};
  int64_t seq_ = 0;  // collectives so far (the same count on every rank)
  Traffic traffic_;
};

}  // namespace spa::dist
