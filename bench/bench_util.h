// Timing and table helpers for the benchmark suites.
#pragma once
#include <cstdio>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace spa::bench {

struct Timing {
  double median_s = 0, min_s = 0;
  int reps = 0;
};

// Runs fn once to warm up (unless warmup = false), then `reps` times; returns median and min.
Timing time_it(const std::function<void()>& fn, int reps, bool warmup = true);

// A markdown table printed to stdout; rows are added as strings.
class Table {
 public:
  explicit Table(std::vector<std::string> header) : header_(std::move(header)) {}
  // Rows are also printed as they come when streaming (long suites show progress).
  void add(std::vector<std::string> row);
  void stream_to(std::FILE* f) { stream_ = f; }
  std::string markdown() const;
  void print() const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::FILE* stream_ = nullptr;
};

// One line naming the machine (CPU model, cores, threads in use) for BENCHMARKS.md.
std::string machine_line();

}  // namespace spa::bench
