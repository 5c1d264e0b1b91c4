#include "bench_util.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <thread>

#include "spa/core/runtime.h"

namespace spa::bench {

Timing time_it(const std::function<void()>& fn, int reps, bool warmup) {
  if (warmup) fn();
  std::vector<double> t;
  for (int i = 0; i < std::max(1, reps); ++i) {
    const auto a = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t.front(), static_cast<int>(t.size())};
}

std::string Table::markdown() const {
  std::string s = "|";
  for (const auto& h : header_) s += " " + h + " |";
  s += "\n|";
  for (size_t i = 0; i < header_.size(); ++i) s += "---|";
  s += "\n";
  for (const auto& r : rows_) {
    s += "|";
    for (const auto& c : r) s += " " + c + " |";
    s += "\n";
  }
  return s;
}

void Table::add(std::vector<std::string> row) {
  if (stream_) {
    std::string line = "  ";
    for (size_t i = 0; i < row.size(); ++i) line += (i ? " | " : "") + row[i];
    std::fprintf(stream_, "%s\n", line.c_str());
    std::fflush(stream_);
  }
  rows_.push_back(std::move(row));
}

void Table::print() const { std::fputs(markdown().c_str(), stdout); }

std::string machine_line() {
  std::string model = "unknown CPU";
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string line; std::getline(cpu, line);)
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return fmt::format("{}, {} hardware threads, {} LibTorch threads (spa's parallel loops on {})", model,
                     std::thread::hardware_concurrency(), runtime_threads(), parallel_for_threads());
}

}  // namespace spa::bench
