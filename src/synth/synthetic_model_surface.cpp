// Surface of the synthetic body: marching tetrahedra of the implicit body on the half-space
// x >= 0 (the cut lies exactly on x = 0 because grid points there have x = 0), an isotropic
// remesher (edge collapse, valence flips, tangential relaxation, projection back onto the
// implicit surface) and mirroring, so the full mesh is closed, manifold, outward oriented and
// exactly mirror-symmetric. Eyeballs are appended as separate closed icospheres.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "spa/core/error.h"
#include "synthetic_model_internal.h"

namespace spa::synth::bodygen {

namespace {

struct Bounds {
  Vec3 lo, hi;
};

double field_fast(const BodyDesign& d, const Vec3& p) { return body_field(d, p); }

Vec3 project(const BodyDesign& d, Vec3 p, bool on_plane, int iters) {
  for (int it = 0; it < iters; ++it) {
    double f = body_field(d, p);
    if (std::abs(f) < 1e-8) break;
    Vec3 g = body_gradient(d, p, 1e-5);
    if (on_plane) g.x() = 0;
    double g2 = g.squaredNorm();
    if (g2 < 1e-12) break;
    Vec3 step = f * g / g2;
    double sn = step.norm();
    if (sn > 0.004) step *= 0.004 / sn;  // never jump to another sheet (between fingers)
    p -= step;
    if (on_plane) p.x() = 0;
  }
  return p;
}

Vec3 tri_normal(const Vec3& a, const Vec3& b, const Vec3& c) { return (b - a).cross(c - a); }

}  // namespace

HalfMesh march_half(const BodyDesign& d, double h) {
  const Bounds bb{Vec3(0, -0.02, -0.20), Vec3(0.93, 1.74, 0.27)};
  const int nx = int(std::ceil((bb.hi.x() - bb.lo.x()) / h)), ny = int(std::ceil((bb.hi.y() - bb.lo.y()) / h)),
            nz = int(std::ceil((bb.hi.z() - bb.lo.z()) / h));
  const int64_t px = nx + 1, py = ny + 1, pz = nz + 1;
  const int64_t npts = px * py * pz;
  auto pos = [&](int64_t i, int64_t j, int64_t k) { return Vec3(i * h, bb.lo.y() + j * h, bb.lo.z() + k * h); };
  constexpr int B = 8;
  HalfMesh m;
  std::unordered_map<uint64_t, int> edge_vertex;
  edge_vertex.reserve(1 << 20);
  std::vector<double> val((B + 1) * (B + 1) * (B + 1));
  const double half_diag = B * h * std::sqrt(3.0) / 2;
  // Kuhn triangulation of the cube: 6 tetrahedra around the main diagonal, consistent across cells.
  static const int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
  for (int bk = 0; bk < nz; bk += B)
    for (int bj = 0; bj < ny; bj += B)
      for (int bi = 0; bi < nx; bi += B) {
        Vec3 c = pos(bi, bj, bk) + Vec3(0.5, 0.5, 0.5) * (B * h);
        if (std::abs(field_fast(d, c)) > 1.3 * half_diag + 2 * h) continue;
        const int ei = std::min(B, nx - bi), ej = std::min(B, ny - bj), ek = std::min(B, nz - bk);
        auto vidx = [&](int i, int j, int k) { return (k * (B + 1) + j) * (B + 1) + i; };
        for (int k = 0; k <= ek; ++k)
          for (int j = 0; j <= ej; ++j)
            for (int i = 0; i <= ei; ++i) {
              double f = field_fast(d, pos(bi + i, bj + j, bk + k));
              if (f == 0) f = 1e-12;
              val[vidx(i, j, k)] = f;
            }
        for (int k = 0; k < ek; ++k)
          for (int j = 0; j < ej; ++j)
            for (int i = 0; i < ei; ++i) {
              double cv[8];
              int64_t gid[8];
              int ci[8][3];
              int nneg = 0;
              for (int b = 0; b < 8; ++b) {
                int di = b & 1, dj = (b >> 1) & 1, dk = (b >> 2) & 1;
                cv[b] = val[vidx(i + di, j + dj, k + dk)];
                ci[b][0] = bi + i + di, ci[b][1] = bj + j + dj, ci[b][2] = bk + k + dk;
                gid[b] = ci[b][0] + px * (ci[b][1] + py * int64_t(ci[b][2]));
                nneg += cv[b] < 0;
              }
              if (nneg == 0 || nneg == 8) continue;
              auto vertex = [&](int a, int b) {
                int64_t ga = gid[a], gb = gid[b];
                if (ga > gb) std::swap(ga, gb), std::swap(a, b);
                uint64_t key = uint64_t(ga) * uint64_t(npts) + uint64_t(gb);
                auto it = edge_vertex.find(key);
                if (it != edge_vertex.end()) return it->second;
                double t = cv[a] / (cv[a] - cv[b]);
                Vec3 pa = pos(ci[a][0], ci[a][1], ci[a][2]), pb = pos(ci[b][0], ci[b][1], ci[b][2]);
                Vec3 p = pa + t * (pb - pa);
                bool plane = ci[a][0] == 0 && ci[b][0] == 0;
                if (plane) p.x() = 0;
                int id = int(m.V.size());
                m.V.push_back(p);
                m.on_plane.push_back(plane);
                edge_vertex.emplace(key, id);
                return id;
              };
              auto mid = [&](int a, int b) {
                return Vec3(0.5 * (ci[a][0] + ci[b][0]), 0.5 * (ci[a][1] + ci[b][1]), 0.5 * (ci[a][2] + ci[b][2]));
              };
              for (const auto& T : kTets) {
                int neg[4], pos_[4], nn = 0, np = 0;
                for (int q = 0; q < 4; ++q) (cv[T[q]] < 0 ? neg[nn++] : pos_[np++]) = T[q];
                if (nn == 0 || nn == 4) continue;
                Vec3 cn = Vec3::Zero(), cp = Vec3::Zero();
                for (int q = 0; q < nn; ++q) cn += Vec3(ci[neg[q]][0], ci[neg[q]][1], ci[neg[q]][2]);
                for (int q = 0; q < np; ++q) cp += Vec3(ci[pos_[q]][0], ci[pos_[q]][1], ci[pos_[q]][2]);
                Vec3 out = cp / np - cn / nn;
                auto emit = [&](int a0, int b0, int a1, int b1, int a2, int b2) {
                  // Orientation from the edge midpoints: never degenerate, always consistent.
                  Vec3 n = tri_normal(mid(a0, b0), mid(a1, b1), mid(a2, b2));
                  int v0 = vertex(a0, b0), v1 = vertex(a1, b1), v2 = vertex(a2, b2);
                  if (n.dot(out) < 0) std::swap(v1, v2);
                  m.F.push_back({v0, v1, v2});
                };
                if (nn == 1 || nn == 3) {
                  int lone = nn == 1 ? neg[0] : pos_[0];
                  int o[3], no = 0;
                  for (int q = 0; q < 4; ++q)
                    if (T[q] != lone) o[no++] = T[q];
                  emit(lone, o[0], lone, o[1], lone, o[2]);
                } else {
                  int a = neg[0], b = neg[1], c2 = pos_[0], d2 = pos_[1];
                  emit(a, c2, a, d2, b, d2);
                  emit(a, c2, b, d2, b, c2);
                }
              }
            }
      }
  return m;
}

namespace {

struct Remesher {
  const BodyDesign& d;
  double s;
  std::vector<Vec3> P;
  std::vector<char> plane, valive, falive;
  std::vector<std::array<int, 3>> F;
  std::vector<std::vector<int>> vf;
  std::vector<uint32_t> version;

  Remesher(const BodyDesign& d_, HalfMesh& m, double s_) : d(d_), s(s_), P(m.V), plane(m.on_plane), F(m.F) {
    valive.assign(P.size(), 1);
    falive.assign(F.size(), 1);
    version.assign(P.size(), 0);
    vf.assign(P.size(), {});
    for (size_t f = 0; f < F.size(); ++f)
      for (int k = 0; k < 3; ++k) vf[F[f][k]].push_back(int(f));
  }

  void neighbours(int v, std::vector<int>& out) const {
    out.clear();
    for (int f : vf[v])
      for (int k = 0; k < 3; ++k)
        if (F[f][k] != v) out.push_back(F[f][k]);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  // Collapses u into v at position p if the result stays manifold and unfolded.
  std::vector<int> edge_faces, nu, nv, opp, common;
  bool try_collapse(int u, int v, const Vec3& p, double max_len) {
    edge_faces.clear(), opp.clear(), common.clear();
    for (int f : vf[u])
      for (int k = 0; k < 3; ++k)
        if (F[f][k] == v) edge_faces.push_back(f);
    if (edge_faces.empty() || edge_faces.size() > 2) return false;
    if (plane[u] && plane[v] && edge_faces.size() != 1) return false;
    for (int f : edge_faces)
      for (int k = 0; k < 3; ++k)
        if (F[f][k] != u && F[f][k] != v) opp.push_back(F[f][k]);
    neighbours(u, nu);
    neighbours(v, nv);
    std::set_intersection(nu.begin(), nu.end(), nv.begin(), nv.end(), std::back_inserter(common));
    std::sort(opp.begin(), opp.end());
    if (common != opp) return false;
    // Each opposite vertex must keep at least 3 neighbours.
    for (int o : opp)
      if (vf[o].size() <= (plane[o] ? 2u : 3u)) return false;
    for (int w : nu)
      if (w != v && (P[w] - p).norm() > max_len) return false;
    for (int w : nv)
      if (w != u && (P[w] - p).norm() > max_len) return false;
    for (int x : {u, v})
      for (int f : vf[x]) {
        if (std::find(edge_faces.begin(), edge_faces.end(), f) != edge_faces.end()) continue;
        Vec3 q[3];
        for (int k = 0; k < 3; ++k) q[k] = (F[f][k] == u || F[f][k] == v) ? p : P[F[f][k]];
        Vec3 n0 = tri_normal(P[F[f][0]], P[F[f][1]], P[F[f][2]]);
        Vec3 n1 = tri_normal(q[0], q[1], q[2]);
        double a1 = n1.norm();
        if (a1 < 1e-13) return false;
        double a0 = n0.norm();
        if (a0 > 1e-13 && n0.dot(n1) < 0.3 * a0 * a1) return false;
      }
    // Apply.
    for (int f : edge_faces) {
      falive[f] = 0;
      for (int k = 0; k < 3; ++k) {
        auto& l = vf[F[f][k]];
        l.erase(std::remove(l.begin(), l.end(), f), l.end());
      }
    }
    for (int f : vf[u]) {
      for (int k = 0; k < 3; ++k)
        if (F[f][k] == u) F[f][k] = v;
      vf[v].push_back(f);
    }
    vf[u].clear();
    valive[u] = 0;
    P[v] = p;
    ++version[v];
    ++version[u];
    return true;
  }

  void collapse_pass() {
    struct Item {
      double ratio;
      int u, v;
      uint32_t vu, vv;
      bool operator<(const Item& o) const { return ratio > o.ratio; }
    };
    std::priority_queue<Item> heap;
    auto push = [&](int a, int b) {
      double t = target_edge(d, 0.5 * (P[a] + P[b]), s);
      double r = (P[a] - P[b]).norm() / t;
      if (r < 0.8) heap.push({r, a, b, version[a], version[b]});
    };
    for (size_t f = 0; f < F.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        int a = F[f][k], b = F[f][(k + 1) % 3];
        if (a < b) push(a, b);
      }
    std::vector<int> nb;
    while (!heap.empty()) {
      Item it = heap.top();
      heap.pop();
      int u = it.u, v = it.v;
      if (!valive[u] || !valive[v] || version[u] != it.vu || version[v] != it.vv) continue;
      if (plane[u] && !plane[v]) std::swap(u, v);  // keep the vertex on the plane
      Vec3 p;
      if (plane[v] && !plane[u]) {
        p = P[v];
      } else {
        p = 0.5 * (P[u] + P[v]);  // projected onto the surface after the pass
        if (plane[u] && plane[v]) p.x() = 0;
      }
      double max_len = 1.35 * target_edge(d, p, s);
      if (!try_collapse(u, v, p, max_len)) {
        if (!(plane[u] || plane[v])) {
          // Try the other end point positions as a fallback.
          if (!try_collapse(u, v, P[v], max_len)) try_collapse(v, u, P[u], max_len);
        }
        if (!valive[u] || !valive[v]) {
          int keep = valive[u] ? u : v;
          neighbours(keep, nb);
          for (int w : nb) push(keep, w);
        }
        continue;
      }
      neighbours(v, nb);
      for (int w : nb) push(v, w);
    }
  }

  void project_all() {
    for (size_t v = 0; v < P.size(); ++v)
      if (valive[v]) P[v] = project(d, P[v], plane[v], 4);
  }

  int valence_target(int v) const { return plane[v] ? 4 : 6; }

  void flip_pass() {
    std::map<std::pair<int, int>, std::vector<int>> ef;
    for (size_t f = 0; f < F.size(); ++f) {
      if (!falive[f]) continue;
      for (int k = 0; k < 3; ++k) {
        int a = F[f][k], b = F[f][(k + 1) % 3];
        ef[{std::min(a, b), std::max(a, b)}].push_back(int(f));
      }
    }
    std::vector<int> val(P.size(), 0), nb;
    for (size_t v = 0; v < P.size(); ++v)
      if (valive[v]) {
        neighbours(int(v), nb);
        val[v] = int(nb.size());
      }
    for (auto& [e, fs] : ef) {
      if (fs.size() != 2) continue;
      int f1 = fs[0], f2 = fs[1];
      if (!falive[f1] || !falive[f2]) continue;
      int a = e.first, b = e.second;
      // Orient: f1 contains a->b.
      auto has_dir = [&](int f, int x, int y) {
        for (int k = 0; k < 3; ++k)
          if (F[f][k] == x && F[f][(k + 1) % 3] == y) return true;
        return false;
      };
      if (!has_dir(f1, a, b)) std::swap(f1, f2);
      if (!has_dir(f1, a, b) || !has_dir(f2, b, a)) continue;
      int c = -1, dd = -1;
      for (int k = 0; k < 3; ++k) {
        if (F[f1][k] != a && F[f1][k] != b) c = F[f1][k];
        if (F[f2][k] != a && F[f2][k] != b) dd = F[f2][k];
      }
      if (c == dd) continue;
      auto dev = [&](int v, int delta) { return std::abs(val[v] + delta - valence_target(v)); };
      int before = dev(a, 0) + dev(b, 0) + dev(c, 0) + dev(dd, 0);
      int after = dev(a, -1) + dev(b, -1) + dev(c, 1) + dev(dd, 1);
      if (after >= before || val[a] <= 3 || val[b] <= 3) continue;
      neighbours(c, nb);
      if (std::find(nb.begin(), nb.end(), dd) != nb.end()) continue;
      Vec3 n_old = tri_normal(P[a], P[b], P[c]).normalized() + tri_normal(P[b], P[a], P[dd]).normalized();
      Vec3 n1 = tri_normal(P[a], P[dd], P[c]), n2 = tri_normal(P[dd], P[b], P[c]);
      if (n1.norm() < 1e-12 || n2.norm() < 1e-12) continue;
      if (n1.normalized().dot(n_old) < 0.6 || n2.normalized().dot(n_old) < 0.6) continue;
      auto min_angle = [&](const Vec3& x, const Vec3& y, const Vec3& z) {
        auto ang = [](const Vec3& p, const Vec3& q, const Vec3& r) {
          return std::acos(std::clamp((q - p).normalized().dot((r - p).normalized()), -1.0, 1.0));
        };
        return std::min({ang(x, y, z), ang(y, z, x), ang(z, x, y)});
      };
      double q_old = std::min(min_angle(P[a], P[b], P[c]), min_angle(P[b], P[a], P[dd]));
      double q_new = std::min(min_angle(P[a], P[dd], P[c]), min_angle(P[dd], P[b], P[c]));
      if (q_new < 0.5 * q_old) continue;
      // Apply: (a,b,c),(b,a,d) -> (a,d,c),(d,b,c).
      auto drop = [&](int v, int f) { vf[v].erase(std::remove(vf[v].begin(), vf[v].end(), f), vf[v].end()); };
      drop(b, f1);
      drop(a, f2);
      F[f1] = {a, dd, c};
      F[f2] = {dd, b, c};
      vf[dd].push_back(f1);
      vf[c].push_back(f2);
      val[a]--, val[b]--, val[c]++, val[dd]++;
      // Faces around the changed edges are refreshed lazily: mark the other map entries stale.
      fs.clear();
    }
  }

  void smooth_pass(double lambda) {
    std::vector<Vec3> np = P;
    std::vector<int> nb;
    for (size_t v = 0; v < P.size(); ++v) {
      if (!valive[v]) continue;
      neighbours(int(v), nb);
      if (nb.empty()) continue;
      Vec3 c = Vec3::Zero();
      int cnt = 0;
      if (plane[v]) {
        for (int w : nb)
          if (plane[w]) c += P[w], ++cnt;
        if (cnt != 2) continue;
      } else {
        for (int w : nb) c += P[w], ++cnt;
      }
      c /= cnt;
      Vec3 g = body_gradient(d, P[v], 1e-5);
      if (plane[v]) g.x() = 0;
      Vec3 n = g.normalized();
      Vec3 delta = c - P[v];
      delta -= delta.dot(n) * n;
      Vec3 q = project(d, P[v] + lambda * delta, plane[v], 3);
      // Keep the move only if no incident triangle folds over.
      bool ok = true;
      for (int f : vf[v]) {
        Vec3 x[3];
        for (int k = 0; k < 3; ++k) x[k] = F[f][k] == int(v) ? q : P[F[f][k]];
        Vec3 nn = tri_normal(x[0], x[1], x[2]);
        Vec3 no = tri_normal(P[F[f][0]], P[F[f][1]], P[F[f][2]]);
        if (nn.norm() < 1e-14 || nn.dot(no) < 0.2 * nn.norm() * no.norm()) {
          ok = false;
          break;
        }
      }
      if (ok) np[v] = q;
    }
    P.swap(np);
  }

  void finish(HalfMesh& m) {
    std::vector<int> remap(P.size(), -1);
    m.V.clear();
    m.on_plane.clear();
    for (size_t v = 0; v < P.size(); ++v)
      if (valive[v] && !vf[v].empty()) {
        remap[v] = int(m.V.size());
        m.V.push_back(P[v]);
        m.on_plane.push_back(plane[v]);
      }
    m.F.clear();
    for (size_t f = 0; f < F.size(); ++f)
      if (falive[f]) m.F.push_back({remap[F[f][0]], remap[F[f][1]], remap[F[f][2]]});
  }
};

}  // namespace

void remesh_half(const BodyDesign& d, HalfMesh& m, double s) {
  Remesher r(d, m, s);
  r.collapse_pass();
  r.project_all();
  for (int it = 0; it < 4; ++it) {
    r.flip_pass();
    r.smooth_pass(0.6);
  }
  r.collapse_pass();
  r.project_all();
  r.flip_pass();
  r.smooth_pass(0.5);
  r.finish(m);
}

namespace {

void icosphere(int level, std::vector<Vec3>& V, std::vector<std::array<int, 3>>& F) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  V = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
       {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& v : V) v.normalize();
  F = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
       {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mids;
    auto mid = [&](int a, int b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mids.find(key);
      if (it != mids.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      mids[key] = int(V.size()) - 1;
      return int(V.size()) - 1;
    };
    std::vector<std::array<int, 3>> nf;
    for (auto& f : F) {
      int a = mid(f[0], f[1]), b = mid(f[1], f[2]), c = mid(f[2], f[0]);
      nf.push_back({f[0], a, c});
      nf.push_back({f[1], b, a});
      nf.push_back({f[2], c, b});
      nf.push_back({a, b, c});
    }
    F.swap(nf);
  }
}

}  // namespace

FullMesh mirror_and_close(const BodyDesign& d, const HalfMesh& half, int eye_level) {
  FullMesh m;
  const int n = int(half.V.size());
  std::vector<int> mir(n);
  m.V = half.V;
  m.mirror.resize(n);
  for (int i = 0; i < n; ++i) {
    if (half.on_plane[i]) {
      mir[i] = i;
      m.V[i].x() = 0;
    } else {
      mir[i] = int(m.V.size());
      m.V.push_back(Vec3(-half.V[i].x(), half.V[i].y(), half.V[i].z()));
    }
  }
  m.mirror.resize(m.V.size());
  for (int i = 0; i < n; ++i) {
    m.mirror[i] = mir[i];
    m.mirror[mir[i]] = i;
  }
  m.F = half.F;
  for (const auto& f : half.F) m.F.push_back({mir[f[0]], mir[f[2]], mir[f[1]]});
  m.eyeball.assign(m.V.size(), -1);
  std::vector<Vec3> SV;
  std::vector<std::array<int, 3>> SF;
  icosphere(eye_level, SV, SF);
  const auto& eye = d.eyes[0];
  const int base_l = int(m.V.size());
  for (const auto& v : SV) m.V.push_back(eye.centre + eye.radius * v);
  const int base_r = int(m.V.size());
  for (const auto& v : SV) {
    Vec3 p = eye.centre + eye.radius * v;
    m.V.push_back(Vec3(-p.x(), p.y(), p.z()));
  }
  for (const auto& f : SF) m.F.push_back({base_l + f[0], base_l + f[1], base_l + f[2]});
  for (const auto& f : SF) m.F.push_back({base_r + f[0], base_r + f[2], base_r + f[1]});
  m.mirror.resize(m.V.size());
  m.eyeball.resize(m.V.size(), -1);
  for (size_t i = 0; i < SV.size(); ++i) {
    m.mirror[base_l + i] = int(base_r + i);
    m.mirror[base_r + i] = int(base_l + i);
    m.eyeball[base_l + i] = d.eyes[0].joint;
    m.eyeball[base_r + i] = d.eyes[1].joint;
  }
  return m;
}

std::vector<Vec3> vertex_normals(const FullMesh& m) {
  std::vector<Vec3> n(m.V.size(), Vec3::Zero());
  for (const auto& f : m.F) {
    Vec3 fn = tri_normal(m.V[f[0]], m.V[f[1]], m.V[f[2]]);
    for (int k = 0; k < 3; ++k) n[f[k]] += fn;
  }
  for (auto& v : n) {
    double l = v.norm();
    if (l > 0) v /= l;
  }
  return n;
}

}  // namespace spa::synth::bodygen
