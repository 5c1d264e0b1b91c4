#include "spa/train/garment_skinning_fit.h"

#include <ATen/Parallel.h>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "spa/avatar/shape_str.h"
#include "spa/avatar/skinning.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/closest_point.h"
#include "spa/train/garment_prior.h"

namespace spa::train {
namespace {

using Mat34 = Eigen::Matrix<float, 3, 4, Eigen::RowMajor>;

// Z [K,K-1]: an orthonormal basis of the vectors whose entries sum to 0 (Helmert's).
Eigen::MatrixXd zero_sum_basis(int K) {
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(K, K - 1);
  for (int j = 1; j < K; ++j) {
    const double s = 1.0 / std::sqrt(static_cast<double>(j) * (j + 1));
    for (int r = 0; r < j; ++r) Z(r, j - 1) = s;
    Z(j, j - 1) = -j * s;
  }
  return Z;
}

// The K bones with the most mass in max(start, reach) over all points (at least 1e-3 of it).
std::vector<int> solved_bones(const MatXf& start, const MatXf& reach, int max_bones) {
  const Eigen::VectorXd mass = start.cwiseMax(reach).cast<double>().colwise().sum().transpose();
  std::vector<int> order(static_cast<size_t>(mass.size()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mass[a] > mass[b]; });
  std::vector<int> out;
  for (const int j : order)
    if (static_cast<int>(out.size()) < max_bones && mass[j] >= 1e-3 * mass.sum()) out.push_back(j);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

GarmentSkinningFit fit_garment_skinning(const MatX3f& positions, const MatX3f& normals, const MatXf& start,
                                        const MatXf& reach, const std::vector<torch::Tensor>& bones,
                                        const std::vector<const Mesh*>& scans, const GarmentSkinningFitOptions& o) {
  const int64_t G = positions.rows();
  SPA_CHECK(G > 0 && normals.rows() == G, "garment skinning fit: {} positions and {} normals (need G > 0 of each)", G,
            normals.rows());
  SPA_CHECK(start.rows() == G && reach.rows() == G && start.cols() == reach.cols() && start.cols() > 0,
            "garment skinning fit: start weights [{},{}] and reach [{},{}] must both be [{},J]", start.rows(),
            start.cols(), reach.rows(), reach.cols(), G);
  SPA_CHECK(!bones.empty() && bones.size() == scans.size(), "garment skinning fit: {} bone sets for {} scans (need >= 1)",
            bones.size(), scans.size());
  SPA_CHECK(o.iterations >= 1 && o.max_bones >= 1 && o.smooth >= 0 && o.prior > 0 && o.point_weight >= 0 &&
                o.cap > 0 && o.k > 0,
            "garment skinning fit: iterations {} and max_bones {} must be >= 1, prior {} and cap {} > 0, smooth {} "
            "and point_weight {} >= 0",
            o.iterations, o.max_bones, o.prior, o.cap, o.smooth, o.point_weight);
  const int64_t J = start.cols();
  const auto F = static_cast<int64_t>(scans.size());
  const torch::Tensor x = to_tensor(positions), nx = to_tensor(normals), w0 = to_tensor(start);
  std::vector<torch::Tensor> bones_f;  // [1,J,4,4] per frame, for avatar::skin_points
  std::vector<std::vector<Mat34>> T(static_cast<size_t>(F));  // the same, per bone, for the solved bones' columns
  std::vector<MatX3f> p0;  // [G,3] per frame: the points posed with the start weights
  std::vector<geometry::ClosestPointQuery> query;
  std::vector<MatX3f> face_normals;
  for (int64_t f = 0; f < F; ++f) {
    SPA_CHECK(scans[f] && scans[f]->faces.rows() > 0, "garment skinning fit: scan {} has no faces", f);
    const auto b = bones[f].to(torch::kCPU, torch::kFloat32).contiguous();
    SPA_CHECK(b.dim() == 3 && b.size(0) == J && b.size(1) == 4 && b.size(2) == 4,
              "garment skinning fit: frame {}'s bones must be [{},4,4], got {}", f, J, avatar::shape_str(b.sizes()));
    const float* d = b.data_ptr<float>();
    for (int64_t j = 0; j < J; ++j) T[f].push_back(Eigen::Map<const Mat34>(d + 16 * j));
    bones_f.push_back(b.unsqueeze(0));
    p0.push_back(to_matx3f(avatar::skin_points(x, torch::Tensor(), w0, bones_f.back()).points[0]));
    query.emplace_back(scans[f]->vertices, scans[f]->faces);
    face_normals.push_back(per_face_normals(scans[f]->vertices, scans[f]->faces));
  }

  GarmentSkinningFit out;
  out.bones = solved_bones(start, reach, o.max_bones);
  out.weights = start;
  const int K = static_cast<int>(out.bones.size()), D = K - 1;
  const Eigen::MatrixXd Z = zero_sum_basis(std::max(K, 1));
  const std::vector<std::vector<int64_t>> adj = garment_graph(positions, o.k);

  // One pass over the frames: the mean capped distance at `w`, and (when H, g are given) each
  // point's normal equations for u at those correspondences.
  auto pass = [&](const MatXf& w, std::vector<Eigen::MatrixXd>* H, std::vector<Eigen::VectorXd>* g) {
    double dist = 0;
    int64_t matched = 0;
    const torch::Tensor wt = to_tensor(w);
    for (int64_t f = 0; f < F; ++f) {
      const auto& Tf = T[static_cast<size_t>(f)];
      const avatar::SkinnedPoints posed = avatar::skin_points(x, nx, wt, bones_f[static_cast<size_t>(f)]);
      const MatX3f p = to_matx3f(posed.points[0]), n = to_matx3f(posed.normals[0]);
      const std::vector<geometry::ClosestPoint> cp = query[static_cast<size_t>(f)].query_all(p);
      for (int64_t i = 0; i < G; ++i) dist += std::min<double>(cp[i].distance, o.cap);
      if (!H) continue;
      std::vector<uint8_t> ok(static_cast<size_t>(G));
      at::parallel_for(0, G, 256, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          const Eigen::Vector3f ns = face_normals[static_cast<size_t>(f)].row(cp[i].face).transpose();
          ok[i] = cp[i].distance <= o.cap && ns.dot(n.row(i).transpose()) >= o.min_cos;
          if (!ok[i]) continue;
          // Columns: the solved bones' transforms of the point; r: from its start-weight position.
          const Eigen::Vector4f xh(positions(i, 0), positions(i, 1), positions(i, 2), 1.0f);
          Eigen::Matrix<double, 3, Eigen::Dynamic> C(3, K);
          for (int k = 0; k < K; ++k) C.col(k) = (Tf[static_cast<size_t>(out.bones[k])] * xh).cast<double>();
          const Eigen::MatrixXd B = C * Z;  // [3,D]: motion of the point per unit u
          const Eigen::Vector3d r = (cp[i].point - p0[static_cast<size_t>(f)].row(i).transpose()).cast<double>(),
                                nd = ns.cast<double>();
          const Eigen::RowVectorXd a = nd.transpose() * B;
          (*H)[i] += (a.transpose() * a + o.point_weight * B.transpose() * B) / static_cast<double>(F);
          (*g)[i] += (a.transpose() * nd.dot(r) + o.point_weight * B.transpose() * r) / static_cast<double>(F);
        }
      });
      matched += std::count(ok.begin(), ok.end(), uint8_t{1});
    }
    if (H) out.matched = static_cast<double>(matched) / static_cast<double>(G * F);
    return 1e3 * dist / static_cast<double>(G * F);
  };

  if (D == 0) {  // one bone: nothing to blend
    out.distance_mm.push_back(pass(out.weights, nullptr, nullptr));
    return out;
  }
  const int64_t n = G * D;
  for (int it = 0; it < o.iterations; ++it) {
    std::vector<Eigen::MatrixXd> H(static_cast<size_t>(G), Eigen::MatrixXd::Zero(D, D));
    std::vector<Eigen::VectorXd> g(static_cast<size_t>(G), Eigen::VectorXd::Zero(D));
    out.distance_mm.push_back(pass(out.weights, &H, &g));
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<size_t>(n) * (D + 12));
    Eigen::VectorXd rhs(n);
    for (int64_t i = 0; i < G; ++i) {
      const double diag = o.prior + o.smooth * static_cast<double>(adj[i].size());
      for (int r = 0; r < D; ++r) {
        rhs[i * D + r] = g[i][r];
        for (int c = 0; c < D; ++c) t.emplace_back(i * D + r, i * D + c, H[i](r, c) + (r == c ? diag : 0.0));
        for (const int64_t j : adj[i]) t.emplace_back(i * D + r, j * D + r, -o.smooth);
      }
    }
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    SPA_CHECK(solver.info() == Eigen::Success, "garment skinning fit: the normal equations of {} unknowns are singular",
              n);
    const Eigen::VectorXd u = solver.solve(rhs);
    for (int64_t i = 0; i < G; ++i) {
      const Eigen::VectorXd dw = Z * u.segment(i * D, D);
      double mass = 0, kept = 0;
      for (int k = 0; k < K; ++k) mass += start(i, out.bones[k]);
      Eigen::VectorXd wk(K);
      for (int k = 0; k < K; ++k) kept += (wk[k] = std::max(0.0, start(i, out.bones[k]) + dw[k]));
      for (int k = 0; k < K; ++k)
        out.weights(i, out.bones[k]) = static_cast<float>(kept > 0 ? wk[k] * mass / kept : start(i, out.bones[k]));
    }
  }
  out.distance_mm.push_back(pass(out.weights, nullptr, nullptr));
  return out;
}

}  // namespace spa::train
