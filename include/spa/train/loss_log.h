// The loss log of a training run: one row per step (stage, step, elapsed seconds, loss terms),
// written as CSV (train_log.csv) and drawn as a loss-curve PNG.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "spa/core/fs.h"

namespace spa::train {

using LossRow = std::map<std::string, double>;

// "total 0.123 chamfer 4.5e-05 ..." for progress lines.
std::string format_row(const LossRow& row);

class LossLog {
 public:
  struct Entry {
    std::string stage;
    int64_t step = 0;
    double seconds = 0;
    LossRow terms;
  };
  void add(const std::string& stage, int64_t step, double seconds, const LossRow& terms);
  const std::vector<Entry>& entries() const { return entries_; }
  // Columns: stage, step, seconds, then every term seen (sorted); absent terms are empty cells.
  std::string to_csv() const;
  static LossLog from_csv(const std::string& csv);
  void write_csv(const fs::path& path) const;  // atomic

 private:
  std::vector<Entry> entries_;
};

// Loss curves (log scale, one panel per stage) as PNG.
void write_loss_plot(const LossLog& log, const fs::path& path);

}  // namespace spa::train
