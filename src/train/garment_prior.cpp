#include "spa/train/garment_prior.h"

#include <ATen/Parallel.h>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "spa/body/parts.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/open_boundary.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/mesh/mesh_checks.h"

namespace spa::train {
namespace {

int64_t find_root(std::vector<int64_t>& parent, int64_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// far_face [F] -> only the faces of far pieces (edge-connected through welded vertices) of at
// least min_area.
void drop_small_pieces(const Mesh& scan, const VecXf& areas, double min_area, std::vector<uint8_t>* far_face) {
  const std::vector<int64_t> ids = geometry::weld_by_position(scan.vertices);
  std::vector<int64_t> parent(static_cast<size_t>(scan.vertices.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  for (int64_t f = 0; f < scan.faces.rows(); ++f)
    if ((*far_face)[f])
      for (int k = 1; k < 3; ++k)
        parent[find_root(parent, ids[scan.faces(f, 0)])] = find_root(parent, ids[scan.faces(f, k)]);
  std::vector<double> piece_area(parent.size(), 0.0);
  for (int64_t f = 0; f < scan.faces.rows(); ++f)
    if ((*far_face)[f]) piece_area[find_root(parent, ids[scan.faces(f, 0)])] += areas[f];
  for (int64_t f = 0; f < scan.faces.rows(); ++f)
    if ((*far_face)[f] && piece_area[find_root(parent, ids[scan.faces(f, 0)])] < min_area) (*far_face)[f] = 0;
}

VecXf distances_to(const geometry::ClosestPointQuery& body, const MatX3f& points) {
  const std::vector<geometry::ClosestPoint> cp = body.query_all(points);
  VecXf d(points.rows());
  for (int64_t i = 0; i < points.rows(); ++i) d[i] = cp[i].distance;
  return d;
}

MatX3f face_centroids(const MatX3f& vertices, const MatX3i& faces) {
  MatX3f c(faces.rows(), 3);
  for (int64_t f = 0; f < faces.rows(); ++f)
    c.row(f) = (vertices.row(faces(f, 0)) + vertices.row(faces(f, 1)) + vertices.row(faces(f, 2))) / 3.0f;
  return c;
}

// Each garment point's part label, by the parts' own rule on its skinning weights [G,J].
torch::Tensor labels_of(const MatXf& weights) {
  const std::vector<int> parts = body::vertex_parts_from_weights(weights);
  return torch::tensor(std::vector<int64_t>(parts.begin(), parts.end()), torch::kInt64);
}

// Faces sharing a vertex with a face in `mask`, plus the mask itself.
std::vector<uint8_t> grow_by_one_ring(const MatX3i& faces, const std::vector<std::vector<int64_t>>& vertex_faces,
                                      const std::vector<uint8_t>& mask) {
  std::vector<uint8_t> grown = mask;
  for (int64_t f = 0; f < faces.rows(); ++f)
    if (mask[static_cast<size_t>(f)])
      for (int k = 0; k < 3; ++k)
        for (const int64_t g : vertex_faces[static_cast<size_t>(faces(f, k))]) grown[static_cast<size_t>(g)] = 1;
  return grown;
}

// Morphological opening of the visible faces (erode `rings` face rings, then dilate as many):
// visible strips and necks narrower than about 2 x rings faces, inside the hidden part, become
// hidden. Wide visible regions come back whole after the dilation.
void open_visible_faces(const MatX3i& faces, int64_t vertex_count, int rings, std::vector<uint8_t>* hidden) {
  std::vector<std::vector<int64_t>> vertex_faces(static_cast<size_t>(vertex_count));
  for (int64_t f = 0; f < faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) vertex_faces[static_cast<size_t>(faces(f, k))].push_back(f);
  std::vector<uint8_t> near_hidden = *hidden;
  for (int r = 0; r < rings; ++r) near_hidden = grow_by_one_ring(faces, vertex_faces, near_hidden);
  std::vector<uint8_t> core(hidden->size());  // visible faces with no hidden face within `rings`
  for (size_t f = 0; f < core.size(); ++f) core[f] = !near_hidden[f];
  for (int r = 0; r < rings; ++r) core = grow_by_one_ring(faces, vertex_faces, core);
  for (size_t f = 0; f < core.size(); ++f)
    if (!core[f]) (*hidden)[f] = 1;
}

}  // namespace

MatXf diffuse_skinning(const MatX3f& points, const VecXf& distance, const MatX3f& body_vertices,
                       const MatXf& body_weights, double sigma) {
  SPA_CHECK(sigma > 0, "diffuse_skinning: sigma {} must be > 0", sigma);
  SPA_CHECK(distance.rows() == points.rows(), "diffuse_skinning: {} distances for {} points", distance.rows(),
            points.rows());
  SPA_CHECK(body_weights.rows() == body_vertices.rows() && body_vertices.rows() > 0,
            "diffuse_skinning: {} weight rows for {} body vertices", body_weights.rows(), body_vertices.rows());
  const geometry::KdTree tree(body_vertices);
  MatXf out = MatXf::Zero(points.rows(), body_weights.cols());
  at::parallel_for(0, points.rows(), 64, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      const double s = std::max(sigma, static_cast<double>(distance[i]));
      // 3 std: the kernel's tail beyond it is below 1.2 % of its peak.
      const auto hits = tree.radius(points.row(i).data(), static_cast<float>(9 * s * s), /*sorted=*/false);
      double total = 0;
      for (const auto& [v, d2] : hits) {
        const double g = std::exp(-d2 / (2 * s * s));
        out.row(i) += static_cast<float>(g) * body_weights.row(v);
        total += g;
      }
      if (total > 0) out.row(i) /= static_cast<float>(total);
      else out.row(i) = body_weights.row(tree.nearest(points.row(i).data()));
    }
  });
  return out;
}

std::vector<std::vector<int64_t>> garment_graph(const MatX3f& points, int k) {
  SPA_CHECK(k > 0, "garment graph: k = {} must be > 0", k);
  const int64_t n = points.rows();
  if (n == 0) return {};
  // The symmetric k-NN graph (an edge when either point is among the other's neighbours), without
  // edges longer than twice the median k-th neighbour distance: a small piece's k nearest points
  // can lie across a gap on another piece, and weights must not travel across it.
  const geometry::KdTree tree(points);
  const int kk = static_cast<int>(std::min<int64_t>(k + 1, n));
  std::vector<int64_t> idx(static_cast<size_t>(n) * kk, -1);
  std::vector<float> d2(static_cast<size_t>(n) * kk, 0.0f), kth(static_cast<size_t>(n), 0.0f);
  for (int64_t i = 0; i < n; ++i) {
    const int got = tree.knn(points.row(i).data(), kk, &idx[i * kk], &d2[i * kk]);
    kth[i] = d2[i * kk + got - 1];
  }
  std::nth_element(kth.begin(), kth.begin() + n / 2, kth.end());
  const float max_d2 = 4 * kth[n / 2];
  std::vector<std::vector<int64_t>> adj(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i)
    for (int q = 0; q < kk; ++q) {
      const int64_t j = idx[i * kk + q];
      if (j >= 0 && j != i && d2[i * kk + q] <= max_d2) adj[i].push_back(j), adj[j].push_back(i);
    }
  for (auto& a : adj) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  return adj;
}

MatXf harmonic_skinning(const MatX3f& points, const MatXf& weights, const std::vector<uint8_t>& anchor, int k,
                        int64_t* interpolated) {
  const int64_t n = points.rows();
  SPA_CHECK(weights.rows() == n && static_cast<int64_t>(anchor.size()) == n,
            "harmonic_skinning: {} weight rows and {} anchor flags for {} points", weights.rows(), anchor.size(), n);
  SPA_CHECK(k > 0, "harmonic_skinning: k = {} must be > 0", k);
  if (interpolated) *interpolated = 0;
  if (n == 0) return weights;
  const std::vector<std::vector<int64_t>> adj = garment_graph(points, k);
  // Pieces of the graph without an anchor keep their rows (nothing to interpolate from).
  std::vector<int64_t> parent(static_cast<size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  for (int64_t i = 0; i < n; ++i)
    for (const int64_t j : adj[i]) parent[find_root(parent, i)] = find_root(parent, j);
  std::vector<uint8_t> anchored_piece(static_cast<size_t>(n), 0);
  for (int64_t i = 0; i < n; ++i)
    if (anchor[i]) anchored_piece[find_root(parent, i)] = 1;
  std::vector<int64_t> unknown(static_cast<size_t>(n), -1);
  int64_t m = 0;
  for (int64_t i = 0; i < n; ++i)
    if (!anchor[i] && anchored_piece[find_root(parent, i)]) unknown[i] = m++;
  MatXf out = weights;
  if (m == 0) return out;
  // Graph Laplacian on the unknowns: deg(i) x_i - sum_{j unknown} x_j = sum_{j anchor} w_j.
  std::vector<Eigen::Triplet<double>> t;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, weights.cols());
  for (int64_t i = 0; i < n; ++i) {
    const int64_t r = unknown[i];
    if (r < 0) continue;
    t.emplace_back(r, r, static_cast<double>(adj[i].size()));
    for (const int64_t j : adj[i]) {
      if (unknown[j] >= 0) t.emplace_back(r, unknown[j], -1.0);
      else rhs.row(r) += weights.row(j).cast<double>();
    }
  }
  Eigen::SparseMatrix<double> L(m, m);
  L.setFromTriplets(t.begin(), t.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
  SPA_CHECK(solver.info() == Eigen::Success, "harmonic_skinning: the graph Laplacian of {} points is singular", m);
  const Eigen::MatrixXd x = solver.solve(rhs);
  for (int64_t i = 0; i < n; ++i) {
    if (unknown[i] < 0) continue;
    Eigen::RowVectorXd row = x.row(unknown[i]).cwiseMax(0.0);  // round-off only: harmonic rows are convex
    out.row(i) = (row / std::max(row.sum(), 1e-12)).cast<float>();
  }
  if (interpolated) *interpolated = m;
  return out;
}

GarmentPrior garment_prior(const Mesh& scan, const MatX3f& body_vertices, const MatX3i& body_faces,
                           const MatXf& body_weights, int64_t body_points, const GarmentOptions& o, uint64_t seed) {
  SPA_CHECK(o.density >= 0 && o.distance > 0 && o.sigma > 0 && o.min_area >= 0,
            "garment points: density {} and min_area {} must be >= 0, distance {} and sigma {} > 0", o.density,
            o.min_area, o.distance, o.sigma);
  SPA_CHECK(o.skinning == "diffused" || o.skinning == "harmonic",
            "garment points: skinning '{}': valid values are 'diffused' and 'harmonic'", o.skinning);
  SPA_CHECK(o.anchor_band >= 0, "garment points: anchor_band {} must be >= 0", o.anchor_band);
  SPA_CHECK(body_points > 0, "garment points: body_points {} must be > 0", body_points);
  validate_mesh(scan, "garment points: template scan");
  GarmentPrior g;
  g.far_face.assign(static_cast<size_t>(scan.faces.rows()), 0);
  g.body_area = face_areas(body_vertices, body_faces).cast<double>().sum();
  if (o.density == 0 || scan.faces.rows() == 0) return g;
  const geometry::ClosestPointQuery body(body_vertices, body_faces);
  const VecXf face_dist = distances_to(body, face_centroids(scan.vertices, scan.faces));
  for (int64_t f = 0; f < scan.faces.rows(); ++f) g.far_face[f] = face_dist[f] > o.distance;
  const VecXf areas = face_areas(scan.vertices, scan.faces);
  drop_small_pieces(scan, areas, o.min_area, &g.far_face);
  for (int64_t f = 0; f < scan.faces.rows(); ++f) g.far_area += g.far_face[f] ? areas[f] : 0.0;
  const auto n = static_cast<int64_t>(std::llround(static_cast<double>(body_points) * o.density * g.far_area /
                                                   std::max(g.body_area, 1e-12)));
  if (n == 0) return g;
  const geometry::SurfaceSamples s =
      geometry::sample_surface(scan, n, seed, std::vector<float>(g.far_face.begin(), g.far_face.end()));
  const VecXf dist = distances_to(body, s.points);
  MatXf w = diffuse_skinning(s.points, dist, body_vertices, body_weights, o.sigma);
  if (o.skinning == "harmonic") {
    const auto reach = static_cast<float>(o.distance + o.anchor_band);
    std::vector<uint8_t> anchor(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) anchor[i] = dist[i] <= reach;
    g.diffused = torch::from_blob(w.data(), {w.rows(), w.cols()}, torch::kFloat32).clone();
    w = harmonic_skinning(s.points, w, anchor, 8, &g.interpolated);
  }
  g.positions = to_tensor(s.points);
  g.normals = to_tensor(s.normals);
  g.weights = torch::from_blob(const_cast<float*>(w.data()), {w.rows(), w.cols()}, torch::kFloat32).clone();
  g.labels = labels_of(w);
  if (g.diffused.defined()) g.harmonic = g.weights;
  return g;
}

void couple_garment(GarmentPrior& g, double beta) {
  SPA_CHECK(beta >= 0 && beta <= 1, "garment coupling: beta {} must be in [0, 1]", beta);
  SPA_CHECK(g.harmonic.defined() && g.diffused.defined(),
            "garment coupling: needs harmonic garment skinning (garment_skinning 'harmonic')");
  set_garment_weights(g, (1 - beta) * g.harmonic + beta * g.diffused);
}

void set_garment_weights(GarmentPrior& g, const torch::Tensor& weights) {
  SPA_CHECK(weights.dim() == 2 && weights.size(0) == g.size(), "garment weights: expected [{},J], got {} rows",
            g.size(), weights.dim() == 2 ? weights.size(0) : -1);
  g.weights = weights.to(torch::kCPU, torch::kFloat32).contiguous();
  g.labels = labels_of(Eigen::Map<const MatXf>(g.weights.data_ptr<float>(), g.weights.size(0), g.weights.size(1)));
}

std::vector<uint8_t> hidden_body_faces(const Mesh& scan, const MatX3f& body_vertices, const MatX3i& body_faces,
                                       double distance, double min_visible_area) {
  SPA_CHECK(distance > 0, "hidden body faces: distance {} must be > 0", distance);
  validate_mesh(scan, "hidden body faces: template scan");
  std::vector<uint8_t> hidden(static_cast<size_t>(body_faces.rows()), 0);
  if (scan.faces.rows() == 0) return hidden;
  const geometry::ClosestPointQuery query(scan.vertices, scan.faces);
  const VecXf d = distances_to(query, face_centroids(body_vertices, body_faces));
  for (int64_t f = 0; f < body_faces.rows(); ++f) hidden[static_cast<size_t>(f)] = d[f] > distance;
  if (min_visible_area <= 0) return hidden;
  open_visible_faces(body_faces, body_vertices.rows(), kHiddenOpeningRings, &hidden);
  // Visible islands: components of the visible faces alone, by area.
  std::vector<int64_t> visible;
  for (int64_t f = 0; f < body_faces.rows(); ++f)
    if (!hidden[static_cast<size_t>(f)]) visible.push_back(f);
  MatX3i vf(static_cast<int64_t>(visible.size()), 3);
  for (size_t i = 0; i < visible.size(); ++i) vf.row(static_cast<int64_t>(i)) = body_faces.row(visible[i]);
  const std::vector<int> island = mesh::face_components(vf, body_vertices.rows());
  if (island.empty()) return hidden;
  const VecXf areas = face_areas(body_vertices, vf);
  std::vector<double> island_area(static_cast<size_t>(*std::max_element(island.begin(), island.end()) + 1), 0.0);
  for (size_t i = 0; i < island.size(); ++i) island_area[static_cast<size_t>(island[i])] += areas[static_cast<int64_t>(i)];
  for (size_t i = 0; i < island.size(); ++i)
    if (island_area[static_cast<size_t>(island[i])] < min_visible_area) hidden[static_cast<size_t>(visible[i])] = 1;
  return hidden;
}

}  // namespace spa::train
