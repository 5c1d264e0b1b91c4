// Progress line for long loops: count, rate, elapsed and ETA, throttled; silent under --quiet.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>

namespace spa {

class Progress {
 public:
  // label: what is counted ("train", "frames"); total: expected count (0 = unknown).
  Progress(std::string label, int64_t total, double min_interval_s = 1.0);
  ~Progress();
  // Advances by n; `status` is appended to the line (for example the current loss terms).
  void tick(int64_t n = 1, const std::string& status = "");
  void set(int64_t done, const std::string& status = "");
  // Counts `done` as finished before this run (a resumed job): shown in the count, left out of
  // the rate and the ETA, which come from this run's own steps.
  void start_at(int64_t done);
  // This run's steps per second (0 before the first step).
  double rate() const;
  // Prints the final line with the total time; called by the destructor if not called before.
  void finish(const std::string& status = "");
  double elapsed_s() const;

 private:
  void print(bool final_line);
  std::string label_, status_;
  int64_t total_, done_ = 0, base_ = 0;
  double min_interval_s_;
  std::chrono::steady_clock::time_point start_, last_print_;
  bool finished_ = false, tty_ = false;
};

// "01:02:03" or "02:03".
std::string format_duration(double seconds);

}  // namespace spa
