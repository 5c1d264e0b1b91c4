#include <set>

#include "spa/core/error.h"
#include "spa/io/image_io.h"
#include "spa/render/plot.h"
#include "spa/train/loss_log.h"

namespace spa::train {

// One log-scale plot over the global step: every stage's total loss, and the geometry stage's
// unweighted terms (the curves Table 3's ablations change).
void write_loss_plot(const LossLog& log, const fs::path& path) {
  std::vector<render::Series> series;
  std::map<std::string, size_t> index;
  auto add = [&](const std::string& name, double x, double y) {
    auto it = index.find(name);
    if (it == index.end()) {
      it = index.emplace(name, series.size()).first;
      series.push_back({name, {}, {}, std::nullopt});
    }
    series[it->second].x.push_back(x);
    series[it->second].y.push_back(y);
  };
  // Shares and diagnostics that train_log.csv also carries.
  static const std::set<std::string> kNotLosses{"beyond_holes", "emd_far", "emd_p99_mm", "correctives_mm"};
  int64_t global = 0;
  for (const auto& e : log.entries()) {
    for (const auto& [k, v] : e.terms) {
      if (k == "total") add(e.stage + " total", static_cast<double>(global), v);
      else if (e.stage == "geometry" && !kNotLosses.count(k)) add(k, static_cast<double>(global), v);
    }
    ++global;
  }
  if (series.empty()) return;
  render::PlotOptions po;
  po.log_y = true;
  po.title = "training losses";
  po.y_label = "loss";
  const auto img = render::plot_curves(series, po);
  io::write_png(path, img);
}

}  // namespace spa::train
