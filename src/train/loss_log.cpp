#include "spa/train/loss_log.h"

#include <fmt/format.h>

#include <set>
#include <sstream>

#include "spa/core/error.h"

namespace spa::train {

std::string format_row(const LossRow& row) {
  std::string s;
  auto it = row.find("total");
  if (it != row.end()) s = fmt::format("loss {:.4g}", it->second);
  for (const auto& [k, v] : row)
    if (k != "total") s += fmt::format(" {} {:.3g}", k, v);
  return s;
}

void LossLog::add(const std::string& stage, int64_t step, double seconds, const LossRow& terms) {
  entries_.push_back({stage, step, seconds, terms});
}

std::string LossLog::to_csv() const {
  std::set<std::string> cols;
  for (const auto& e : entries_)
    for (const auto& [k, v] : e.terms) cols.insert(k);
  std::string out = "stage,step,seconds";
  for (const auto& c : cols) out += "," + c;
  out += "\n";
  for (const auto& e : entries_) {
    out += fmt::format("{},{},{:.3f}", e.stage, e.step, e.seconds);
    for (const auto& c : cols) {
      auto it = e.terms.find(c);
      out += it == e.terms.end() ? std::string(",") : fmt::format(",{:.9g}", it->second);
    }
    out += "\n";
  }
  return out;
}

LossLog LossLog::from_csv(const std::string& csv) {
  LossLog log;
  std::istringstream in(csv);
  std::string line;
  if (!std::getline(in, line)) return log;
  std::vector<std::string> header;
  {
    std::istringstream h(line);
    std::string c;
    while (std::getline(h, c, ',')) header.push_back(c);
  }
  SPA_CHECK(header.size() >= 3 && header[0] == "stage" && header[1] == "step" && header[2] == "seconds",
            "loss log: unexpected header '{}'", line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    size_t pos = 0;
    while (true) {
      const size_t e = line.find(',', pos);
      cells.push_back(line.substr(pos, e == std::string::npos ? std::string::npos : e - pos));
      if (e == std::string::npos) break;
      pos = e + 1;
    }
    SPA_CHECK(cells.size() == header.size(), "loss log: row '{}' has {} cells, the header {}", line, cells.size(),
              header.size());
    Entry e;
    e.stage = cells[0];
    e.step = std::stoll(cells[1]);
    e.seconds = std::stod(cells[2]);
    for (size_t i = 3; i < cells.size(); ++i)
      if (!cells[i].empty()) e.terms[header[i]] = std::stod(cells[i]);
    log.entries_.push_back(std::move(e));
  }
  return log;
}

void LossLog::write_csv(const fs::path& path) const { write_text_atomic(path, to_csv()); }

}  // namespace spa::train
