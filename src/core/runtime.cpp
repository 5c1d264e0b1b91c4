#include "spa/core/runtime.h"

#include <ATen/Parallel.h>

#include <atomic>
#include <cstdint>

#include <malloc.h>
#include <torch/torch.h>

#include <thread>

namespace spa {

void configure_allocator() {
  // glibc mmaps blocks above 128 KiB and returns them on free: at 51,200 points every activation
  // is such a block, and the page faults made a training step 2-3x slower (docs/METHOD.md section 13).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_ARENA_MAX, 4);
}

void configure_runtime(const RuntimeOptions& options) {
  static bool allocator_done = false;
  if (!allocator_done) {
    configure_allocator();
    allocator_done = true;
  }
  int threads = options.threads;
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(threads);
}

int runtime_threads() { return torch::get_num_threads(); }

int parallel_for_threads() {
  std::atomic<int> seen{0};
  std::atomic<uint64_t> mask{0};
  at::parallel_for(0, 2, 1, [&](int64_t, int64_t) {
    const uint64_t bit = uint64_t(1) << (at::get_thread_num() & 63);
    if (!(mask.fetch_or(bit) & bit)) ++seen;
  });
  return seen.load();
}

}  // namespace spa
