// Marching cubes with a table derived at start-up from one consistent face rule (see header).
// Cube corners are numbered by bits (x = bit 0, y = bit 1, z = bit 2); edge e = axis * 4 + the
// two other corner bits; a corner bit in a config is set when that corner is inside (f < iso).
#include "spa/mesh/marching_cubes.h"

#include <ATen/Parallel.h>
#include <Eigen/Geometry>

#include <array>
#include <functional>
#include <vector>

#include "spa/core/error.h"

namespace spa::mesh {
namespace {

struct McTable {
  // tris[c]: up to 12 triangles (3 local edge ids each), count[c] triangles.
  std::array<std::array<int8_t, 36>, 256> tris{};
  std::array<uint8_t, 256> count{};
  // Cycles that no fan can triangulate without a diagonal across an ambiguous face; they get a
  // vertex at their centroid (rare: only configs with ambiguous faces).
  std::array<std::vector<std::vector<int8_t>>, 256> center_cycles;
};

int edge_of(int a, int b) {
  const int diff = a ^ b;
  const int axis = diff == 1 ? 0 : diff == 2 ? 1 : 2;
  const int c = a & ~diff;  // the corner with bit `axis` cleared
  int other = 0, bit = 0;
  for (int d = 0; d < 3; ++d)
    if (d != axis) other |= ((c >> d) & 1) << bit++;
  return axis * 4 + other;
}

Eigen::Vector3d edge_midpoint(int e) {
  const int axis = e / 4, other = e % 4;
  Eigen::Vector3d p;
  int bit = 0;
  for (int d = 0; d < 3; ++d) p[d] = d == axis ? 0.5 : double((other >> bit++) & 1);
  return p;
}

McTable build_table() {
  // Faces as corner cycles, counter-clockwise seen from outside the cube.
  static const int faces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  McTable t;
  for (int config = 0; config < 256; ++config) {
    std::array<int, 12> next;
    next.fill(-1);
    for (const auto& f : faces) {
      // Around the face, each inside run starts after an "entry" edge and ends at an "exit"
      // edge. Each exit is linked to the entry of its own run, so an ambiguous face (inside
      // corners on a diagonal) cuts both inside corners off. The rule sees only the face's
      // corners, and the neighbouring cube walks the face the other way round, so both cubes
      // produce the same segments with opposite directions: a closed, oriented surface.
      for (int s = 0; s < 4; ++s) {
        const int a = f[s], b = f[(s + 1) % 4];
        const bool ia = (config >> a) & 1, ib = (config >> b) & 1;
        if (!(ia && !ib)) continue;  // find exits: inside -> outside
        int r = s;                   // walk back to the start of this inside run
        while (true) {
          const int p = f[(r + 3) % 4];
          if (!((config >> p) & 1)) break;
          r = (r + 3) % 4;
        }
        const int entry = edge_of(f[(r + 3) % 4], f[r]);
        const int exit = edge_of(a, b);
        SPA_CHECK(next[exit] < 0, "marching cubes table: edge {} used twice (config {})", exit, config);
        next[exit] = entry;
      }
    }
    std::array<bool, 12> seen{};
    int n = 0;
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0 || seen[e]) continue;
      std::vector<int> cycle;
      for (int v = e; !seen[v]; v = next[v]) {
        SPA_CHECK(next[v] >= 0, "marching cubes table: open cycle (config {})", config);
        seen[v] = true;
        cycle.push_back(v);
      }
      // A fan diagonal joining two vertices of an ambiguous face that the face rule did not
      // pair would also be a diagonal candidate in the neighbouring cube: >2 faces on an edge.
      auto conflict = [&](int e1, int e2) {
        for (const auto& f : faces) {
          int hits = 0, crossings = 0;
          for (int s = 0; s < 4; ++s) {
            const int e = edge_of(f[s], f[(s + 1) % 4]);
            hits += e == e1 || e == e2;
            crossings += ((config >> f[s]) & 1) != ((config >> f[(s + 1) % 4]) & 1);
          }
          if (hits == 2 && crossings == 4) return true;
        }
        return false;
      };
      const int len = static_cast<int>(cycle.size());
      int apex = -1;
      for (int a = 0; a < len && apex < 0; ++a) {
        bool ok = true;
        for (int j = 2; j + 1 < len && ok; ++j) ok = !conflict(cycle[a], cycle[(a + j) % len]);
        if (ok) apex = a;
      }
      if (apex < 0) {
        t.center_cycles[config].emplace_back(cycle.begin(), cycle.end());
        continue;
      }
      for (int i = 1; i + 1 < len; ++i) {
        t.tris[config][3 * n + 0] = static_cast<int8_t>(cycle[apex]);
        t.tris[config][3 * n + 1] = static_cast<int8_t>(cycle[(apex + i) % len]);
        t.tris[config][3 * n + 2] = static_cast<int8_t>(cycle[(apex + i + 1) % len]);
        ++n;
      }
    }
    SPA_CHECK(n <= 12, "marching cubes table: {} triangles for config {}", n, config);
    t.count[config] = static_cast<uint8_t>(n);
  }
  // Orientation: with corner 0 alone inside, the triangle must face away from corner 0.
  const auto* tr = &t.tris[1][0];
  const Eigen::Vector3d a = edge_midpoint(tr[0]), b = edge_midpoint(tr[1]), c = edge_midpoint(tr[2]);
  const bool flip = (b - a).cross(c - a).sum() < 0;
  if (flip)
    for (auto& row : t.tris)
      for (int i = 0; i < 12; ++i) std::swap(row[3 * i + 1], row[3 * i + 2]);
  if (flip)
    for (auto& cycles : t.center_cycles)
      for (auto& cyc : cycles) std::reverse(cyc.begin(), cyc.end());
  return t;
}

const McTable& table() {
  static const McTable t = build_table();
  return t;
}

struct Chunk {
  std::vector<float> pos;   // 3 per vertex
  std::vector<int> tris;    // local vertex ids; -(k + 1) is cycle centre k
  std::vector<float> centers;  // 3 per centre vertex
  int n_first = 0;          // vertices on the first node plane (shared with the previous chunk)
  int n_last = 0;           // vertices on the last node plane (shared with the next chunk)
  int count() const { return static_cast<int>(pos.size() / 3); }
};

void run_chunk(const GridView& g, float iso, int x0, int x1, Chunk* out) {
  const McTable& T = table();
  const int ny = g.dims[1], nz = g.dims[2];
  const int64_t plane = int64_t(ny) * nz;
  std::vector<uint8_t> mask[2] = {std::vector<uint8_t>(plane), std::vector<uint8_t>(plane)};
  std::vector<int> py[2] = {std::vector<int>(plane, -1), std::vector<int>(plane, -1)};
  std::vector<int> pz[2] = {std::vector<int>(plane, -1), std::vector<int>(plane, -1)};
  std::vector<int> px(plane, -1);
  auto add_vertex = [&](int i, int j, int k, int axis, float f0, float f1) {
    float t = (iso - f0) / (f1 - f0);
    t = std::min(0.999f, std::max(0.001f, t));  // keep welded vertices distinct (no zero-area faces)
    double p[3] = {double(i), double(j), double(k)};
    p[axis] += t;
    for (int d = 0; d < 3; ++d) out->pos.push_back(static_cast<float>(g.origin[d] + g.h * p[d]));
    return out->count() - 1;
  };
  auto mask_plane = [&](int i) {
    auto& m = mask[i & 1];
    const float* base = g.data + i * g.stride_i;
    for (int j = 0; j < ny; ++j) {
      const float* row = base + j * g.stride_j;
      for (int k = 0; k < nz; ++k) m[j * nz + k] = row[k] < iso;
    }
  };
  // y and z edges of node plane i (its mask must be computed).
  auto plane_vertices = [&](int i) {
    const auto& m = mask[i & 1];
    auto& ay = py[i & 1];
    auto& az = pz[i & 1];
    const float* base = g.data + i * g.stride_i;
    for (int j = 0; j < ny; ++j) {
      const float* row = base + j * g.stride_j;
      for (int k = 0; k < nz; ++k) {
        const int64_t q = int64_t(j) * nz + k;
        ay[q] = az[q] = -1;
        if (j + 1 < ny && m[q] != m[q + nz]) ay[q] = add_vertex(i, j, k, 1, row[k], row[k + g.stride_j]);
        if (k + 1 < nz && m[q] != m[q + 1]) az[q] = add_vertex(i, j, k, 2, row[k], row[k + 1]);
      }
    }
  };
  // Vertex order: plane x0, then per slab its x edges and the next plane, so the chunk's last
  // node plane is its trailing block (the next chunk starts with the same plane).
  mask_plane(x0);
  plane_vertices(x0);
  out->n_first = out->count();
  for (int i = x0; i < x1; ++i) {
    mask_plane(i + 1);
    const auto& m0 = mask[i & 1];
    const auto& m1 = mask[(i + 1) & 1];
    const float* b0 = g.data + i * g.stride_i;
    const float* b1 = b0 + g.stride_i;
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        const int64_t q = int64_t(j) * nz + k;
        px[q] = m0[q] != m1[q] ? add_vertex(i, j, k, 0, b0[j * g.stride_j + k], b1[j * g.stride_j + k]) : -1;
      }
    const int before_plane = out->count();
    plane_vertices(i + 1);
    out->n_last = out->count() - before_plane;
    const int* ey[2] = {py[i & 1].data(), py[(i + 1) & 1].data()};
    const int* ez[2] = {pz[i & 1].data(), pz[(i + 1) & 1].data()};
    for (int j = 0; j + 1 < ny; ++j)
      for (int k = 0; k + 1 < nz; ++k) {
        const int64_t q = int64_t(j) * nz + k;
        // Corner bits: x = bit 0, y = bit 1, z = bit 2 -> corner index x + 2y + 4z.
        const int config = m0[q] | (m1[q] << 1) | (m0[q + nz] << 2) | (m1[q + nz] << 3) |
                           (m0[q + 1] << 4) | (m1[q + 1] << 5) | (m0[q + nz + 1] << 6) | (m1[q + nz + 1] << 7);
        if (config == 0 || config == 255) continue;
        // Edge ids, a row per axis, each row in the order of the other two corner bits: axis 0 (x edge)
        // at corner (0, y, z), other = y + 2z; axis 1 at (x, 0, z), x + 2z; axis 2 at (x, y, 0), x + 2y.
        const int ids[12] = {px[q],    px[q + nz], px[q + 1],     px[q + nz + 1],
                             ey[0][q], ey[1][q],   ey[0][q + 1],  ey[1][q + 1],
                             ez[0][q], ez[1][q],   ez[0][q + nz], ez[1][q + nz]};
        const int8_t* tr = T.tris[config].data();
        for (int t = 0; t < T.count[config]; ++t)
          for (int v = 0; v < 3; ++v) out->tris.push_back(ids[tr[3 * t + v]]);
        for (const auto& cyc : T.center_cycles[config]) {
          float c[3] = {0, 0, 0};
          for (int8_t e : cyc)
            for (int d = 0; d < 3; ++d) c[d] += out->pos[3 * size_t(ids[e]) + d];
          for (int d = 0; d < 3; ++d) out->centers.push_back(c[d] / cyc.size());
          const int center = -static_cast<int>(out->centers.size() / 3);  // -(k + 1): kept apart so
                                                                          // the plane order holds
          for (size_t v = 0; v < cyc.size(); ++v) {
            out->tris.push_back(center);
            out->tris.push_back(ids[cyc[v]]);
            out->tris.push_back(ids[cyc[(v + 1) % cyc.size()]]);
          }
        }
      }
  }
}

}  // namespace

void marching_cubes(const GridView& g, float iso, MatX3f* vertices, MatX3i* faces) {
  SPA_CHECK(g.data != nullptr && g.dims[0] >= 2 && g.dims[1] >= 2 && g.dims[2] >= 2,
            "marching_cubes: grid needs at least 2 nodes per axis, got {}x{}x{}", g.dims[0], g.dims[1], g.dims[2]);
  table();  // build once, outside the parallel region
  const int cells = g.dims[0] - 1;
  const int nchunks = std::max(1, std::min(cells, at::get_num_threads() * 2));
  std::vector<Chunk> chunks(nchunks);
  at::parallel_for(0, nchunks, 1, [&](int64_t b, int64_t e) {
    for (int64_t c = b; c < e; ++c) {
      const int x0 = int(c * cells / nchunks), x1 = int((c + 1) * cells / nchunks);
      run_chunk(g, iso, x0, x1, &chunks[c]);
    }
  });
  // Weld chunk seams: a chunk's first node plane is the previous chunk's last, vertices in the
  // same order, so they map onto the previous chunk's trailing block.
  std::vector<int> base(nchunks), owned(nchunks);
  int64_t nv = 0, nf = 0;
  for (int c = 0; c < nchunks; ++c) {
    SPA_CHECK(c == 0 || chunks[c].n_first == chunks[c - 1].n_last,
              "marching cubes: chunk seam mismatch ({} vs {} vertices)", chunks[c].n_first, chunks[c - 1].n_last);
    owned[c] = chunks[c].count() - (c > 0 ? chunks[c].n_first : 0);
    base[c] = static_cast<int>(nv);
    nv += owned[c];
    nf += static_cast<int64_t>(chunks[c].tris.size() / 3);
  }
  std::vector<int> center_base(nchunks);
  for (int c = 0; c < nchunks; ++c) {
    center_base[c] = static_cast<int>(nv);
    nv += static_cast<int64_t>(chunks[c].centers.size() / 3);
  }
  std::function<int(int, int)> global = [&](int c, int l) -> int {
    if (c > 0 && l < chunks[c].n_first) return global(c - 1, chunks[c - 1].count() - chunks[c].n_first + l);
    return base[c] + l - (c > 0 ? chunks[c].n_first : 0);
  };
  vertices->resize(nv, 3);
  faces->resize(nf, 3);
  at::parallel_for(0, nchunks, 1, [&](int64_t b, int64_t e) {
    for (int64_t c = b; c < e; ++c) {
      const Chunk& ch = chunks[c];
      const int skip = c > 0 ? ch.n_first : 0;
      std::copy(ch.pos.begin() + 3 * skip, ch.pos.end(), vertices->data() + 3 * int64_t(base[c]));
      std::copy(ch.centers.begin(), ch.centers.end(), vertices->data() + 3 * int64_t(center_base[c]));
      int64_t f0 = 0;
      for (int64_t d = 0; d < c; ++d) f0 += static_cast<int64_t>(chunks[d].tris.size() / 3);
      int32_t* out = faces->data() + 3 * f0;
      const int off = base[c] - skip;
      for (size_t t = 0; t < ch.tris.size(); ++t) {
        const int l = ch.tris[t];
        out[t] = l < 0 ? center_base[c] - l - 1 : (c > 0 && l < skip) ? global(static_cast<int>(c), l) : off + l;
      }
    }
  });
}

}  // namespace spa::mesh
