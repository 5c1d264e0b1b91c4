// Data-parallel steps (issue #17): how a global batch is split across ranks, and the one
// all-reduce per optimizer step that turns each rank's gradients into the global batch's.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "spa/dist/process_group.h"

namespace spa::dist {

// Items [begin, end) of a global batch of n for `rank` of `world`: contiguous, disjoint, sizes
// differing by at most one, in rank order (rank 0 first), so the shards cover 0..n-1 once.
struct Shard {
  int64_t begin = 0, end = 0;
  int64_t size() const { return end - begin; }
};
Shard shard_of(int64_t n, int rank, int world);

// Each rank's loss is the mean over its shard; the global batch's loss is the mean over all
// items, i.e. sum over ranks of (shard / global) x (the rank's mean). So every gradient and every
// logged term is scaled by `weight` = shard / global and summed over ranks, in one all-reduce of
// one flat float32 buffer. Terms that do not depend on the batch (a regulariser on the networks
// alone) come out unchanged, since the weights sum to 1. Parameters whose gradient is undefined
// are skipped (the same on every rank: same config, same graph). `terms` may be null.
void allreduce_gradients(ProcessGroup& group, const std::vector<torch::Tensor>& params, double weight,
                         std::map<std::string, double>* terms, const std::string& what);

// Rank 0's values of `tensors` (parameters, buffers, learned tensors) on every rank, in place.
void broadcast_tensors(ProcessGroup& group, const std::vector<torch::Tensor>& tensors, const std::string& what);

}  // namespace spa::dist
