// Process-wide settings that decide whether LibTorch is fast on our CPUs (docs/METHOD.md section 13):
// thread count, glibc allocator thresholds (big tensors must not be mmap'd and freed each step)
// and OpenMP's wait policy.
#pragma once

namespace spa {

struct RuntimeOptions {
  int threads = 0;  // 0 = all hardware threads
};

// Call once, early (main and the test main do). Safe to call again to change the thread count.
void configure_runtime(const RuntimeOptions& options = {});

// Applies the allocator settings only (done first thing in main, before any large allocation).
void configure_allocator();

// Number of LibTorch intra-op threads currently in use.
int runtime_threads();

// Threads that one at::parallel_for in spa's own code actually runs on (2 work items). ATen's
// parallel_for is a header template: a translation unit compiled without OpenMP runs it on one
// thread whatever runtime_threads() says, so this is what tests and `bench` check.
int parallel_for_threads();

}  // namespace spa
