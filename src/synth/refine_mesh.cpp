#include "refine_mesh.h"

#include <queue>
#include <unordered_map>

#include "spa/core/error.h"

namespace spa::synth::detail {
namespace {

uint64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

}  // namespace

Refined refine_longest_edges(const MatX3f& V0, const MatX3i& F0, int64_t target) {
  Refined r;
  const int64_t nv0 = V0.rows();
  r.stencil.resize(static_cast<size_t>(nv0));
  for (int64_t v = 0; v < nv0; ++v)
    r.stencil[static_cast<size_t>(v)] = {std::make_pair(static_cast<int>(v), 1.0f), std::make_pair(0, 0.0f),
                                         std::make_pair(0, 0.0f)};
  std::vector<Eigen::Vector3f> pos(static_cast<size_t>(nv0));
  for (int64_t v = 0; v < nv0; ++v) pos[static_cast<size_t>(v)] = V0.row(v).transpose();
  std::vector<std::array<int, 3>> faces(static_cast<size_t>(F0.rows()));
  for (int64_t f = 0; f < F0.rows(); ++f) faces[static_cast<size_t>(f)] = {F0(f, 0), F0(f, 1), F0(f, 2)};
  // Edge -> incident faces (up to 2 on a manifold; more are split together).
  std::unordered_map<uint64_t, std::vector<int>> edge_faces;
  edge_faces.reserve(faces.size() * 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) edge_faces[edge_key(faces[f][k], faces[f][(k + 1) % 3])].push_back(static_cast<int>(f));
  using Entry = std::pair<float, uint64_t>;
  std::priority_queue<Entry> heap;
  auto len2 = [&](uint64_t e) {
    const int a = static_cast<int>(e >> 32), b = static_cast<int>(e & 0xffffffffu);
    return (pos[static_cast<size_t>(a)] - pos[static_cast<size_t>(b)]).squaredNorm();
  };
  for (const auto& [e, fs] : edge_faces) heap.emplace(len2(e), e);

  auto mix = [&](int a, int b) {
    // Stencil of the midpoint: the union of both endpoints' stencils, halved. Both endpoints lie
    // in one original triangle (edges are only ever split), so at most 3 entries survive.
    std::array<std::pair<int, float>, 6> acc{};
    int n = 0;
    for (int src : {a, b})
      for (const auto& [i, w] : r.stencil[static_cast<size_t>(src)]) {
        if (w == 0) continue;
        int k = 0;
        while (k < n && acc[static_cast<size_t>(k)].first != i) ++k;
        if (k == n) acc[static_cast<size_t>(n++)] = {i, 0.0f};
        acc[static_cast<size_t>(k)].second += 0.5f * w;
      }
    std::sort(acc.begin(), acc.begin() + n, [](const auto& x, const auto& y) { return x.second > y.second; });
    std::array<std::pair<int, float>, 3> out{std::make_pair(0, 0.0f), std::make_pair(0, 0.0f), std::make_pair(0, 0.0f)};
    float sum = 0;
    for (int k = 0; k < std::min(n, 3); ++k) out[static_cast<size_t>(k)] = acc[static_cast<size_t>(k)], sum += acc[static_cast<size_t>(k)].second;
    for (auto& p : out) p.second /= sum;
    return out;
  };

  while (static_cast<int64_t>(faces.size()) < target && !heap.empty()) {
    const auto [l2, e] = heap.top();
    heap.pop();
    auto it = edge_faces.find(e);
    if (it == edge_faces.end() || it->second.empty() || len2(e) != l2) continue;  // stale
    const int a = static_cast<int>(e >> 32), b = static_cast<int>(e & 0xffffffffu);
    const int m = static_cast<int>(pos.size());
    pos.push_back(0.5f * (pos[static_cast<size_t>(a)] + pos[static_cast<size_t>(b)]));
    r.stencil.push_back(mix(a, b));
    const std::vector<int> incident = it->second;
    edge_faces.erase(it);
    for (int f : incident) {
      auto tri = faces[static_cast<size_t>(f)];
      int k = 0;  // rotate so that the split edge is (tri[0], tri[1])
      while (!((tri[k] == a && tri[(k + 1) % 3] == b) || (tri[k] == b && tri[(k + 1) % 3] == a))) ++k;
      const int p = tri[k], q = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
      // (p, q, c) -> (p, m, c) in place and (m, q, c) new.
      auto& qc = edge_faces[edge_key(q, c)];
      std::replace(qc.begin(), qc.end(), f, static_cast<int>(faces.size()));
      faces[static_cast<size_t>(f)] = {p, m, c};
      faces.push_back({m, q, c});
      const int g = static_cast<int>(faces.size()) - 1;
      edge_faces[edge_key(p, m)].push_back(f);
      edge_faces[edge_key(m, q)].push_back(g);
      auto& mc = edge_faces[edge_key(m, c)];
      mc.push_back(f);
      mc.push_back(g);
      for (uint64_t ne : {edge_key(p, m), edge_key(m, q), edge_key(m, c)}) heap.emplace(len2(ne), ne);
    }
  }
  r.faces.resize(static_cast<int64_t>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) r.faces.row(static_cast<int64_t>(f)) << faces[f][0], faces[f][1], faces[f][2];
  return r;
}

}  // namespace spa::synth::detail
