#include "scan_capture.h"

#include <Eigen/Geometry>
#include <ATen/Parallel.h>
#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "spa/core/error.h"
#include "spa/geometry/embree_scene.h"

namespace spa::synth::detail {
namespace {

// Appends vertex `src` of m as a new vertex (position, colour, label); returns its index.
int copy_vertex(Mesh* m, int64_t src, const Eigen::Vector3f& position) {
  const int64_t v = m->vertices.rows();
  m->vertices.conservativeResize(v + 1, 3);
  m->vertices.row(v) = position.transpose();
  if (m->colors.rows() > 0) {
    m->colors.conservativeResize(v + 1, 3);
    m->colors.row(v) = m->colors.row(src);
  }
  if (m->labels.rows() > 0) {
    m->labels.conservativeResize(v + 1);
    m->labels[v] = m->labels[src];
  }
  return static_cast<int>(v);
}

void add_face(Mesh* m, std::vector<int>* source_face, int a, int b, int c, int source) {
  const int64_t f = m->faces.rows();
  m->faces.conservativeResize(f + 1, 3);
  m->faces.row(f) << a, b, c;
  source_face->push_back(source);
}

}  // namespace

std::vector<char> visible_faces(const MatX3f& vertices, const MatX3i& faces, const std::vector<char>& exempt,
                                const CaptureRig& rig) {
  SPA_CHECK(exempt.size() == static_cast<size_t>(faces.rows()), "visible_faces: {} exempt flags for {} faces",
            exempt.size(), faces.rows());
  const geometry::EmbreeScene scene = geometry::EmbreeScene::triangles(vertices, faces);
  const Eigen::Vector3f centre = vertices.colwise().mean();
  const float floor_y = vertices.col(1).minCoeff();
  std::vector<Eigen::Vector3f> cameras;
  for (size_t r = 0; r < rig.heights.size(); ++r)
    for (int a = 0; a < rig.azimuths; ++a) {
      const float t = 6.2831853f * (a + 0.5f * static_cast<float>(r % 2)) / rig.azimuths;  // rows staggered
      cameras.emplace_back(centre.x() + rig.distance * std::sin(t), floor_y + rig.heights[r],
                           centre.z() + rig.distance * std::cos(t));
    }
  const MatX3f fn = per_face_normals(vertices, faces);
  std::vector<char> seen(static_cast<size_t>(faces.rows()), 0);
  at::parallel_for(0, faces.rows(), 1024, [&](int64_t b, int64_t e) {
    RTCIntersectContext ctx;
    for (int64_t f = b; f < e; ++f) {
      if (exempt[static_cast<size_t>(f)]) {
        seen[static_cast<size_t>(f)] = 1;
        continue;
      }
      const Eigen::Vector3f c = (vertices.row(faces(f, 0)) + vertices.row(faces(f, 1)) + vertices.row(faces(f, 2))) / 3.0f;
      const Eigen::Vector3f n = fn.row(f);
      if (n.y() < -0.5f && c.y() < floor_y + rig.floor_contact) continue;  // a sole on the floor
      const Eigen::Vector3f org = c + 1e-4f * n;  // off the face itself
      for (const Eigen::Vector3f& cam : cameras) {
        Eigen::Vector3f d = cam - org;
        const float dist = d.norm();
        d /= dist;
        if (d.dot(n) < rig.min_incidence) continue;  // seen from behind or too obliquely
        RTCRay ray;
        ray.org_x = org.x(), ray.org_y = org.y(), ray.org_z = org.z();
        ray.dir_x = d.x(), ray.dir_y = d.y(), ray.dir_z = d.z();
        ray.tnear = 0, ray.tfar = dist, ray.mask = 0xFFFFFFFFu, ray.flags = 0, ray.time = 0, ray.id = 0;
        rtcInitIntersectContext(&ctx);
        rtcOccluded1(scene.scene(), &ctx, &ray);
        if (ray.tfar >= 0) {  // Embree sets tfar to -inf when the ray is blocked
          seen[static_cast<size_t>(f)] = 1;
          break;
        }
      }
    }
  });
  return seen;
}

void split_chart_seams(Mesh* scan) {
  SPA_CHECK(scan->labels.rows() == scan->vertices.rows(), "split_chart_seams: the scan needs one label per vertex");
  const int64_t V = scan->vertices.rows(), F = scan->faces.rows();
  // copies[v]: (chart, vertex id) pairs; the first chart met keeps the original vertex.
  std::vector<std::vector<std::pair<int, int>>> copies(static_cast<size_t>(V));
  for (int64_t f = 0; f < F; ++f) {
    const int chart = scan->labels[scan->faces(f, 0)];
    for (int k = 0; k < 3; ++k) {
      const int v = scan->faces(f, k);
      auto& list = copies[static_cast<size_t>(v)];
      int id = -1;
      for (const auto& [c, i] : list)
        if (c == chart) id = i;
      if (id < 0) {
        id = list.empty() ? v : copy_vertex(scan, v, scan->vertices.row(v).transpose());
        list.emplace_back(chart, id);
      }
      scan->faces(f, k) = id;
    }
  }
  scan->normals = per_vertex_normals(scan->vertices, scan->faces);
}

void add_debris(int count, Rng& rng, Mesh* scan, std::vector<int>* source_face) {
  SPA_CHECK(count >= 0, "add_debris: count {} must be >= 0", count);
  SPA_CHECK(source_face->size() == static_cast<size_t>(scan->faces.rows()), "add_debris: {} source faces for {} faces",
            source_face->size(), scan->faces.rows());
  if (count == 0 || scan->faces.rows() == 0) return;
  const MatX3f vn = per_vertex_normals(scan->vertices, scan->faces);
  const int64_t F0 = scan->faces.rows();
  for (int i = 0; i < count; ++i) {
    // A floating triangle off a random vertex, along its normal.
    const int64_t f = static_cast<int64_t>(rng.below(static_cast<uint64_t>(F0)));
    const int v = scan->faces(f, 0);
    const Eigen::Vector3f n = vn.row(v), p = scan->vertices.row(v).transpose() + float(rng.uniform(0.01, 0.03)) * n;
    Eigen::Vector3f t = n.unitOrthogonal(), s = n.cross(t);
    const int a = copy_vertex(scan, v, p), b = copy_vertex(scan, v, p + 0.006f * t),
              c = copy_vertex(scan, v, p + 0.006f * s);
    add_face(scan, source_face, a, b, c, (*source_face)[static_cast<size_t>(f)]);
    // A fin on an edge of another face: that edge now has three faces.
    const int64_t g = static_cast<int64_t>(rng.below(static_cast<uint64_t>(F0)));
    const int e0 = scan->faces(g, 0), e1 = scan->faces(g, 1);
    const Eigen::Vector3f mid = 0.5f * (scan->vertices.row(e0) + scan->vertices.row(e1)).transpose();
    const int tip = copy_vertex(scan, e0, mid + 0.005f * vn.row(e0).transpose());
    add_face(scan, source_face, e1, e0, tip, (*source_face)[static_cast<size_t>(g)]);
  }
  scan->normals = per_vertex_normals(scan->vertices, scan->faces);
}

void shuffle_order(Rng& rng, Mesh* scan, std::vector<int>* source_face) {
  const int64_t V = scan->vertices.rows(), F = scan->faces.rows();
  SPA_CHECK(source_face->size() == static_cast<size_t>(F), "shuffle_order: {} source faces for {} faces",
            source_face->size(), F);
  auto permutation = [&](int64_t n) {
    std::vector<int> p(static_cast<size_t>(n));
    std::iota(p.begin(), p.end(), 0);
    for (int64_t i = n - 1; i > 0; --i) std::swap(p[static_cast<size_t>(i)], p[rng.below(static_cast<uint64_t>(i + 1))]);
    return p;
  };
  const std::vector<int> to_old = permutation(V);  // new vertex i is old vertex to_old[i]
  std::vector<int> to_new(static_cast<size_t>(V));
  for (int64_t i = 0; i < V; ++i) to_new[static_cast<size_t>(to_old[static_cast<size_t>(i)])] = static_cast<int>(i);
  Mesh out = *scan;
  for (int64_t i = 0; i < V; ++i) {
    const int64_t o = to_old[static_cast<size_t>(i)];
    out.vertices.row(i) = scan->vertices.row(o);
    if (scan->normals.rows() == V) out.normals.row(i) = scan->normals.row(o);
    if (scan->colors.rows() == V) out.colors.row(i) = scan->colors.row(o);
    if (scan->labels.rows() == V) out.labels[i] = scan->labels[o];
  }
  const std::vector<int> face_order = permutation(F);
  std::vector<int> sources(static_cast<size_t>(F));
  for (int64_t i = 0; i < F; ++i) {
    const int64_t o = face_order[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) out.faces(i, k) = to_new[static_cast<size_t>(scan->faces(o, k))];
    sources[static_cast<size_t>(i)] = (*source_face)[static_cast<size_t>(o)];
  }
  *scan = std::move(out);
  *source_face = std::move(sources);
}

}  // namespace spa::synth::detail
