#include "spa/train/garment_coupling.h"

#include <algorithm>

#include "spa/avatar/shape_str.h"
#include "spa/avatar/skinning.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/closest_point.h"

namespace spa::train {

GarmentCoupling fit_garment_coupling(const torch::Tensor& positions, const torch::Tensor& harmonic,
                                     const torch::Tensor& diffused, const std::vector<torch::Tensor>& bones,
                                     const std::vector<const Mesh*>& scans, int grid, double cap) {
  SPA_CHECK(positions.dim() == 2 && positions.size(1) == 3 && positions.size(0) > 0,
            "garment coupling: positions must be [G,3] with G > 0, got {}", avatar::shape_str(positions.sizes()));
  const int64_t G = positions.size(0);
  SPA_CHECK(harmonic.dim() == 2 && harmonic.size(0) == G && harmonic.sizes() == diffused.sizes(),
            "garment coupling: harmonic {} and diffused {} weights must both be [{},J]",
            avatar::shape_str(harmonic.sizes()), avatar::shape_str(diffused.sizes()), G);
  SPA_CHECK(!bones.empty() && bones.size() == scans.size(), "garment coupling: {} bone sets for {} scans (need >= 1)",
            bones.size(), scans.size());
  SPA_CHECK(grid >= 2 && cap > 0, "garment coupling: grid {} must be >= 2 and cap {} > 0", grid, cap);
  torch::NoGradGuard no_grad;
  const auto x = positions.to(torch::kCPU, torch::kFloat32);
  const auto wh = harmonic.to(torch::kCPU, torch::kFloat32), wd = diffused.to(torch::kCPU, torch::kFloat32);
  GarmentCoupling out;
  for (int i = 0; i < grid; ++i) out.betas.push_back(static_cast<double>(i) / (grid - 1));
  std::vector<double> sum(static_cast<size_t>(grid), 0.0);
  for (size_t f = 0; f < scans.size(); ++f) {
    SPA_CHECK(scans[f] && scans[f]->faces.rows() > 0, "garment coupling: scan {} has no faces", f);
    const auto b = bones[f].to(torch::kCPU, torch::kFloat32);
    SPA_CHECK(b.dim() == 3 && b.size(0) == wh.size(1) && b.size(1) == 4 && b.size(2) == 4,
              "garment coupling: frame {}'s bones must be [{},4,4], got {}", f, wh.size(1), avatar::shape_str(b.sizes()));
    auto posed = [&](const torch::Tensor& w) {
      return to_matx3f(avatar::skin_points(x, torch::Tensor(), w, b.unsqueeze(0)).points[0]);
    };
    const MatX3f ph = posed(wh), pd = posed(wd);
    const geometry::ClosestPointQuery scan(scans[f]->vertices, scans[f]->faces);
    for (int i = 0; i < grid; ++i) {
      const auto beta = static_cast<float>(out.betas[static_cast<size_t>(i)]);
      const MatX3f p = (1 - beta) * ph + beta * pd;
      double s = 0;
      for (const auto& c : scan.query_all(p)) s += std::min<double>(c.distance, cap);
      sum[static_cast<size_t>(i)] += s / static_cast<double>(G);
    }
  }
  for (double s : sum) out.distance_mm.push_back(1e3 * s / static_cast<double>(scans.size()));
  const auto best = std::min_element(out.distance_mm.begin(), out.distance_mm.end()) - out.distance_mm.begin();
  out.beta = out.betas[static_cast<size_t>(best)];
  return out;
}

}  // namespace spa::train
