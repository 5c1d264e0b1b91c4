// A bounded prefetching queue: one background thread produces items (loads and samples scan
// frames) while the consumer (the trainer) works on earlier ones, so training never waits on disk.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "spa/core/error.h"

namespace spa::data {

template <class T>
class PrefetchQueue {
 public:
  // `produce` is called on the background thread until it returns std::nullopt (the end) or
  // throws; at most `capacity` produced items wait for the consumer. An exception is rethrown
  // by next() in the consumer after the items produced before it.
  PrefetchQueue(std::function<std::optional<T>()> produce, size_t capacity = 4)
      : produce_(std::move(produce)), capacity_(capacity) {
    SPA_CHECK(capacity_ >= 1, "PrefetchQueue: capacity must be >= 1, got {}", capacity_);
    SPA_CHECK(static_cast<bool>(produce_), "PrefetchQueue: empty producer function");
    thread_ = std::thread([this] { run(); });
  }
  // Convenience: items produce(0), produce(1), ..., produce(count - 1), in that order.
  PrefetchQueue(std::function<T(int64_t)> produce, int64_t count, size_t capacity = 4)
      : PrefetchQueue(
            [produce = std::move(produce), count, i = int64_t{0}]() mutable -> std::optional<T> {
              if (i >= count) return std::nullopt;
              return produce(i++);
            },
            capacity) {}
  PrefetchQueue(const PrefetchQueue&) = delete;
  PrefetchQueue& operator=(const PrefetchQueue&) = delete;
  // Stops the producer (after the item it is making) and joins the thread.
  ~PrefetchQueue() { stop(); }

  // Blocks until the next item is ready; std::nullopt after the last one. Rethrows the
  // producer's exception once the items before it are consumed.
  std::optional<T> next() {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [this] { return !items_.empty() || done_; });
    if (!items_.empty()) {
      T item = std::move(items_.front());
      items_.pop_front();
      space_.notify_one();
      return item;
    }
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      std::rethrow_exception(e);
    }
    return std::nullopt;
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    space_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void run() {
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        space_.wait(lock, [this] { return items_.size() < capacity_ || stop_; });
        if (stop_) break;
      }
      try {
        std::optional<T> item = produce_();
        std::lock_guard<std::mutex> lock(mutex_);
        if (!item) break;
        items_.push_back(std::move(*item));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        break;
      }
      ready_.notify_one();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    ready_.notify_all();
  }

  std::function<std::optional<T>()> produce_;
  size_t capacity_;
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<T> items_;
  std::exception_ptr error_;
  bool stop_ = false, done_ = false;
  std::thread thread_;
};

}  // namespace spa::data
