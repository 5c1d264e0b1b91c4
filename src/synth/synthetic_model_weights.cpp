// Skinning weights and joint regressor of the synthetic body.
// Weights: each primitive carries a 1-D partition of unity along its bone (parent | joint |
// child, blended over bands around the joints); a vertex mixes the partitions of the primitives
// it lies on, with memberships that fall to exactly zero a few millimetres (fingers) to a few
// centimetres (torso) away from the nearest primitive, so nothing bleeds between fingers or legs.
// A short diffusion on the mesh then smooths the result. Regressor: per joint, a non-negative
// combination of nearby vertices of the same limb that reproduces the joint exactly.
#include <algorithm>
#include <cmath>

#include "spa/core/error.h"
#include "synthetic_model_internal.h"

namespace spa::synth::bodygen {

namespace {

// Joint weights of one primitive at p (accumulated into w with factor m).
void primitive_partition(const BodyDesign& d, const Primitive& q, const Vec3& p, double m, Eigen::RowVectorXd& w) {
  const auto& parents = smplx_parents();
  const int j = q.joint, par = parents[j];
  Vec3 u = q.bone_b - q.bone_a;
  const double L = u.norm();
  u /= L;
  const double s = (p - q.bone_a).dot(u);
  double w_child = 0, w_par = 0;
  if (q.tail >= 0 && q.band_b > 0) w_child = sstep((s - L) / q.band_b);
  if (par >= 0 && q.band_a > 0) {
    double sp = s;
    if (q.parent_axis) {
      Vec3 up = d.joints[j] - d.joints[par];
      double Lp = up.norm();
      sp = (p - d.joints[par]).dot(up / Lp) - Lp;
    }
    w_par = sstep(-sp / q.band_a);
  }
  double sum = w_child + w_par;
  if (sum > 1) w_child /= sum, w_par /= sum;
  w[j] += m * (1 - w_child - w_par);
  if (w_child > 0) w[q.tail] += m * w_child;
  if (w_par > 0) w[par] += m * w_par;
}

std::vector<std::vector<int>> vertex_neighbours(const FullMesh& m) {
  std::vector<std::vector<int>> nb(m.V.size());
  for (const auto& f : m.F)
    for (int k = 0; k < 3; ++k) {
      nb[f[k]].push_back(f[(k + 1) % 3]);
      nb[f[k]].push_back(f[(k + 2) % 3]);
    }
  for (auto& l : nb) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  return nb;
}

}  // namespace

Eigen::MatrixXd skinning_weights(const BodyDesign& d, const FullMesh& m) {
  const int V = int(m.V.size());
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(V, kJoints);
  std::vector<double> f;
  for (int v = 0; v < V; ++v) {
    Eigen::RowVectorXd w = Eigen::RowVectorXd::Zero(kJoints);
    if (m.eyeball[v] >= 0) {
      W(v, m.eyeball[v]) = 1;
      continue;
    }
    const Vec3& p = m.V[v];
    primitive_values(d, p, f);
    double fmin = 1e9;
    for (size_t i = 0; i < f.size(); ++i)
      if (!d.prims[i].subtract) fmin = std::min(fmin, f[i]);
    double msum = 0;
    for (size_t i = 0; i < f.size(); ++i) {
      const auto& q = d.prims[i];
      if (q.subtract) continue;
      double u = (f[i] - fmin) / q.tau;
      if (u >= 1) continue;
      double mm = (1 - u) * (1 - u);
      primitive_partition(d, q, p, mm, w);
      msum += mm;
    }
    W.row(v) = w / msum;
  }
  // Diffusion along the surface (geodesic by construction: it never jumps a gap).
  auto nb = vertex_neighbours(m);
  for (int it = 0; it < 4; ++it) {
    Eigen::MatrixXd W2 = W;
    for (int v = 0; v < V; ++v) {
      if (m.eyeball[v] >= 0 || nb[v].empty()) continue;
      Eigen::RowVectorXd avg = Eigen::RowVectorXd::Zero(kJoints);
      for (int w : nb[v]) avg += W.row(w);
      avg /= double(nb[v].size());
      W2.row(v) = 0.5 * W.row(v) + 0.5 * avg;
    }
    W.swap(W2);
  }
  // Exact mirror symmetry and exact partition of unity.
  Eigen::MatrixXd S = W;
  for (int v = 0; v < V; ++v) {
    int mv = m.mirror[v];
    for (int j = 0; j < kJoints; ++j) S(v, j) = 0.5 * (W(v, j) + W(mv, mirror_joint(j)));
  }
  for (int v = 0; v < V; ++v) {
    for (int j = 0; j < kJoints; ++j)
      if (S(v, j) < 1e-7) S(v, j) = 0;
    S.row(v) /= S.row(v).sum();
  }
  return S;
}

namespace {

// min |w - w0|^2  s.t.  sum_i w_i x_i = target, sum_i w_i = 1, w >= 0 (active set). Returns false
// if no non-negative solution was found.
bool constrained_weights(const std::vector<Vec3>& X, const Vec3& target, const Eigen::VectorXd& w0,
                         Eigen::VectorXd& w) {
  const int n = int(X.size());
  std::vector<char> active(n, 1);
  for (int iter = 0; iter < n; ++iter) {
    std::vector<int> idx;
    for (int i = 0; i < n; ++i)
      if (active[i]) idx.push_back(i);
    if (idx.size() < 4) return false;
    Eigen::MatrixXd A(4, idx.size());
    Eigen::VectorXd x0(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      A.block<3, 1>(0, k) = X[idx[k]];
      A(3, k) = 1;
      x0[k] = w0[idx[k]];
    }
    Eigen::Vector4d b;
    b << target, 1.0;
    Eigen::Matrix4d AAt = A * A.transpose();
    Eigen::LDLT<Eigen::Matrix4d> ldlt(AAt);
    if (ldlt.info() != Eigen::Success) return false;
    Eigen::VectorXd x = x0 + A.transpose() * ldlt.solve(b - A * x0);
    if (!x.allFinite() || (A * x - b).norm() > 1e-9) return false;
    double worst = 0;
    int wi = -1;
    for (size_t k = 0; k < idx.size(); ++k)
      if (x[k] < worst) worst = x[k], wi = idx[k];
    if (wi < 0) {
      w = Eigen::VectorXd::Zero(n);
      for (size_t k = 0; k < idx.size(); ++k) w[idx[k]] = x[k];
      return true;
    }
    // Drop every negative entry at once (fast), the most negative first if few remain.
    for (size_t k = 0; k < idx.size(); ++k)
      if (x[k] < 0) active[idx[k]] = 0;
  }
  return false;
}

}  // namespace

Eigen::MatrixXd joint_regressor(const BodyDesign& d, const FullMesh& m, const Eigen::MatrixXd& W,
                                std::array<Vec3, kJoints>& joints_out) {
  const int V = int(m.V.size());
  const auto& parents = smplx_parents();
  std::vector<std::vector<int>> children(kJoints);
  for (int j = 1; j < kJoints; ++j) children[parents[j]].push_back(j);
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(kJoints, V);
  for (int j = 0; j < kJoints; ++j) {
    int mj = mirror_joint(j);
    if (mj < j) continue;  // right joints: mirrored below
    const Vec3 J = d.joints[j];
    std::vector<int> cand;
    if (j == 23) {
      for (int v = 0; v < V; ++v)
        if (m.eyeball[v] == 23) cand.push_back(v);
      for (int v : cand) R(j, v) = 1.0 / cand.size();
    } else {
      // Vertices of this limb (weights on the joint, its parent or children) near the joint.
      std::vector<double> dist(V, 1e9);
      double nearest = 1e9;
      // Coarse meshes have few vertices on a fingertip: relax the limb threshold if needed.
      for (double threshold : {0.2, 0.05, 1e-9}) {
        for (int v = 0; v < V; ++v) {
          if (m.eyeball[v] >= 0) continue;
          double lw = W(v, j) + (parents[j] >= 0 ? W(v, parents[j]) : 0);
          for (int c : children[j]) lw += W(v, c);
          if (lw < threshold) continue;
          dist[v] = (m.V[v] - J).norm();
          nearest = std::min(nearest, dist[v]);
        }
        if (nearest < 1) break;
      }
      SPA_CHECK(nearest < 1, "synthetic model: joint {} has no vertices of its limb", j);
      bool ok = false;
      for (double factor : {1.8, 2.5, 3.5}) {
        double radius = factor * nearest;
        cand.clear();
        for (int v = 0; v < V; ++v)
          if (dist[v] < radius) cand.push_back(v);
        std::vector<Vec3> X;
        Eigen::VectorXd w0(cand.size()), w;
        for (size_t k = 0; k < cand.size(); ++k) {
          X.push_back(m.V[cand[k]]);
          w0[k] = std::exp(-std::pow(dist[cand[k]] / radius, 2) * 2);
        }
        w0 /= w0.sum();
        if (constrained_weights(X, J, w0, w)) {
          for (size_t k = 0; k < cand.size(); ++k) R(j, cand[k]) = w[k];
          ok = true;
          break;
        }
      }
      if (!ok) {
        // No exact non-negative solution: fall back to a smooth average (the joint moves a bit).
        double sum = 0;
        for (int v : cand) sum += std::exp(-std::pow(dist[v] / (2.5 * nearest), 2) * 2);
        for (int v : cand) R(j, v) = std::exp(-std::pow(dist[v] / (2.5 * nearest), 2) * 2) / sum;
      }
    }
    if (mj == j) {
      // Midline joint: symmetrise (keeps the constraints: mirrored vertices share y and z).
      Eigen::RowVectorXd r = R.row(j);
      for (int v = 0; v < V; ++v) R(j, v) = 0.5 * (r[v] + r[m.mirror[v]]);
    } else {
      for (int v = 0; v < V; ++v) R(mj, m.mirror[v]) = R(j, v);
    }
  }
  for (int j = 0; j < kJoints; ++j) {
    R.row(j) /= R.row(j).sum();
    Vec3 acc = Vec3::Zero();
    for (int v = 0; v < V; ++v)
      if (R(j, v) != 0) acc += R(j, v) * m.V[v];
    joints_out[j] = acc;
  }
  return R;
}

}  // namespace spa::synth::bodygen
