#include "spa/core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

#include "spa/core/log.h"
#include "spa/core/stopwatch.h"

namespace spa {

std::string format_duration(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  const auto t = static_cast<int64_t>(s + 0.5);
  if (t >= 3600) return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
  return fmt::format("{:02}:{:02}", t / 60, t % 60);
}

Progress::Progress(std::string label, int64_t total, double min_interval_s)
    : label_(std::move(label)), total_(total), min_interval_s_(min_interval_s),
      start_(std::chrono::steady_clock::now()), last_print_(start_), tty_(isatty(fileno(stderr))) {}

Progress::~Progress() {
  if (!finished_) finish(status_);
}

double Progress::elapsed_s() const { return since(start_); }

void Progress::tick(int64_t n, const std::string& status) { set(done_ + n, status); }

void Progress::start_at(int64_t done) { done_ = base_ = done; }

double Progress::rate() const {
  const double el = elapsed_s();
  return el > 0 ? static_cast<double>(done_ - base_) / el : 0.0;
}

void Progress::set(int64_t done, const std::string& status) {
  done_ = done;
  if (!status.empty()) status_ = status;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_print_).count() >= min_interval_s_) {
    last_print_ = now;
    print(false);
  }
}

void Progress::finish(const std::string& status) {
  if (finished_) return;
  finished_ = true;
  if (!status.empty()) status_ = status;
  print(true);
}

void Progress::print(bool final_line) {
  if (log::quiet()) return;
  const double el = elapsed_s();
  const double rate = this->rate();
  std::string line = fmt::format("[{}] {}", label_, done_);
  if (total_ > 0) line += fmt::format("/{} ({:.0f}%)", total_, 100.0 * done_ / total_);
  line += fmt::format(" {:.2f}/s elapsed {}", rate, format_duration(el));
  if (!final_line && total_ > 0 && rate > 0) line += " ETA " + format_duration((total_ - done_) / rate);
  if (!status_.empty()) line += " | " + status_;
  if (tty_ && !final_line) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(stderr, "%s%s\n", tty_ ? "\r\033[K" : "", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace spa
