// Peak heap in use while an object is alive, sampled by a background thread (glibc mallinfo2;
// large blocks stay on the heap because configure_allocator raises the mmap threshold, and
// mmapped blocks are counted too). Works for code we do not own (Open3D) as well as ours.
#pragma once
#include <malloc.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <thread>

namespace spa::mesh::detail {

inline size_t heap_in_use() {
  const struct mallinfo2 mi = mallinfo2();
  return mi.uordblks + mi.hblkhd;
}

class HeapProbe {
 public:
  HeapProbe() : start_(heap_in_use()), peak_(start_) {
    thread_ = std::thread([this] {
      while (!stop_.load(std::memory_order_relaxed)) {
        sample();
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    });
  }
  ~HeapProbe() { stop(); }
  // Stops sampling; returns the peak above the level at construction.
  size_t stop() {
    if (thread_.joinable()) {
      stop_ = true;
      thread_.join();
      sample();
    }
    return peak_ > start_ ? peak_ - start_ : 0;
  }

 private:
  void sample() {
    const size_t now = heap_in_use();
    if (now > peak_) peak_ = now;
  }
  size_t start_, peak_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace spa::mesh::detail
