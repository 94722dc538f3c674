// ContactIndex: seeded area-uniform surface samples in a nanoflann 1.4 KD-tree (toolchain P12 API).
#include "longmotion/contact_index.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <nanoflann.hpp>

#include "scene_internal.h"

namespace lm {

namespace {
struct Cloud {
  const Points* pts = nullptr;
  size_t kdtree_get_point_count() const { return size_t(pts->rows()); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*pts)(Eigen::Index(i), Eigen::Index(d)); }
  template <class BBOX>
  bool kdtree_get_bbox(BBOX&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3, uint32_t>;

/// Portable uniform double in [0, 1) from a 64-bit Mersenne twister (same on every platform).
inline double uniform01(std::mt19937_64& r) { return double(r() >> 11) * (1.0 / 9007199254740992.0); }
}  // namespace

struct ContactIndex::Impl {
  Points points;
  std::vector<int> tri;
  std::vector<int> faceObject;
  std::vector<detail::PreparedTri> tris;
  Cloud cloud;
  std::unique_ptr<Tree> tree;
  std::unique_ptr<Tree> helper;  // owns the nodes of the subtree built on the second thread
};

namespace {
/// nanoflann 1.4's buildIndex() with the two subtrees below the root split built concurrently
/// (the helper tree's pool owns the second subtree's nodes). The root split is the one
/// divideTree() would make, so the tree is identical to Tree's own single-threaded build.
void buildTree(ContactIndex::Impl& impl, int threads) {
  using Node = Tree::Node;
  using BBox = Tree::BoundingBox;
  const nanoflann::KDTreeSingleIndexAdaptorParams params(16, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex);
  impl.tree = std::make_unique<Tree>(3, impl.cloud, params);
  Tree& T = *impl.tree;
  T.m_size = impl.cloud.kdtree_get_point_count();
  T.m_size_at_index_build = T.m_size;
  T.init_vind();
  if (T.m_size == 0) return;
  T.computeBoundingBox(T.root_bbox);
  const size_t n = T.m_size;
#ifdef __EMSCRIPTEN__
  threads = 1;
#endif
  if (threads <= 1 || n <= 2 * T.m_leaf_max_size) {
    T.root_node = T.divideTree(T, 0, n, T.root_bbox);
    return;
  }
  impl.helper = std::make_unique<Tree>(3, impl.cloud, params);
  Tree& H = *impl.helper;
  Node* node = T.pool.template allocate<Node>();
  size_t idx = 0;
  Tree::Dimension cutfeat = 0;
  float cutval = 0;
  T.middleSplit_(T, 0, n, idx, cutfeat, cutval, T.root_bbox);
  node->node_type.sub.divfeat = cutfeat;
  BBox lb(T.root_bbox), rb(T.root_bbox);
  lb[cutfeat].high = cutval;
  rb[cutfeat].low = cutval;
  H.vAcc.resize(n);
  std::copy(T.vAcc.begin() + std::ptrdiff_t(idx), T.vAcc.end(), H.vAcc.begin() + std::ptrdiff_t(idx));
  detail::parallelFor(2, 2, [&](int b, int, int) {
    if (b == 0) node->child1 = T.divideTree(T, 0, idx, lb);
    else node->child2 = H.divideTree(H, idx, n, rb);
  });
  std::copy(H.vAcc.begin() + std::ptrdiff_t(idx), H.vAcc.end(), T.vAcc.begin() + std::ptrdiff_t(idx));
  H.vAcc = {};
  node->node_type.sub.divlow = lb[cutfeat].high;
  node->node_type.sub.divhigh = rb[cutfeat].low;
  for (int i = 0; i < 3; ++i) {
    T.root_bbox[size_t(i)].low = std::min(lb[size_t(i)].low, rb[size_t(i)].low);
    T.root_bbox[size_t(i)].high = std::max(lb[size_t(i)].high, rb[size_t(i)].high);
  }
  T.root_node = node;
}
}  // namespace

ContactIndex ContactIndex::build(const Scene& scene, const ContactOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (scene.faces.rows() == 0) throw Error(scene.source + ": the scene has no triangles (cannot build a contact index)");
  if (!(o.spacing > 0)) throw Error(scene.source + ": contact sample spacing must be positive");
  auto impl = std::make_shared<Impl>();
  impl->tris = detail::prepareTriangles(scene);
  impl->faceObject = scene.faceObject;
  const int F = int(scene.faces.rows());
  const double inv = 1.0 / (double(o.spacing) * double(o.spacing));
  std::mt19937_64 rng(o.seed);
  // Counts: floor(area / spacing² + u), u ~ U[0, 1) → expected count = area / spacing².
  std::vector<int> count(static_cast<size_t>(F));
  double total = 0;
  for (int f = 0; f < F; ++f) {
    const auto& t = impl->tris[size_t(f)];
    const double area = 0.5 * Eigen::Vector3d(t.bx, t.by, t.bz).cross(Eigen::Vector3d(t.cx, t.cy, t.cz)).norm();
    count[size_t(f)] = int(std::floor(area * inv + uniform01(rng)));
    total += count[size_t(f)];
  }
  if (total > double(o.maxSamples))
    throw Error(scene.source + ": " + std::to_string(size_t(total)) + " contact samples at spacing " +
                std::to_string(o.spacing) + " m exceed the budget of " + std::to_string(o.maxSamples) +
                " (use a larger spacing)");
  if (total == 0) throw Error(scene.source + ": the scene surface is too small to sample");
  impl->points.resize(Eigen::Index(total), 3);
  impl->tri.resize(size_t(total));
  Eigen::Index n = 0;
  for (int f = 0; f < F; ++f) {
    const auto& t = impl->tris[size_t(f)];
    for (int c = 0; c < count[size_t(f)]; ++c) {
      double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
      const float v = float(r1 * (1 - r2)), w = float(r1 * r2);
      impl->points(n, 0) = t.ax + v * t.bx + w * t.cx;
      impl->points(n, 1) = t.ay + v * t.by + w * t.cy;
      impl->points(n, 2) = t.az + v * t.bz + w * t.cz;
      impl->tri[size_t(n)] = f;
      ++n;
    }
  }
  impl->cloud.pts = &impl->points;
  const auto t1 = std::chrono::steady_clock::now();
  buildTree(*impl, o.threads);
  if (std::getenv("LM_SDF_PROFILE"))
    std::fprintf(stderr, "contact sample %.3f s  tree %.3f s (%zu samples)\n", std::chrono::duration<double>(t1 - t0).count(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), size_t(total));
  ContactIndex out;
  out.impl_ = impl;
  out.spacing_ = o.spacing;
  out.buildSeconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

ContactHit ContactIndex::nearest(const Vec3& q) const {
  ContactHit h;
  if (!impl_) return h;
  uint32_t idx = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float, uint32_t> rs(1);
  rs.init(&idx, &d2);
  const float qq[3] = {q.x(), q.y(), q.z()};
  impl_->tree->findNeighbors(rs, qq, nanoflann::SearchParams(32, 0.0f, false));
  h.sample = int(idx);
  h.point = impl_->points.row(idx).transpose();
  h.distance = std::sqrt(d2);
  h.triangle = impl_->tri[idx];
  h.object = impl_->faceObject.empty() ? -1 : impl_->faceObject[size_t(h.triangle)];
  return h;
}

ContactHit ContactIndex::nearestSurface(const Vec3& q) const {
  ContactHit h = nearest(q);
  if (h.sample < 0) return h;
  const auto& t = impl_->tris[size_t(h.triangle)];
  float v, w;
  const float d2 = t.dist2(q.x(), q.y(), q.z(), &v, &w);
  h.point = Vec3(t.ax + v * t.bx + w * t.cx, t.ay + v * t.by + w * t.cy, t.az + v * t.bz + w * t.cz);
  h.distance = std::sqrt(d2);
  return h;
}

void ContactIndex::radius(const Vec3& q, float r, std::vector<std::pair<uint32_t, float>>& out) const {
  out.clear();
  if (!impl_) return;
  const float qq[3] = {q.x(), q.y(), q.z()};
  impl_->tree->radiusSearch(qq, r * r, out, nanoflann::SearchParams(32, 0.0f, false));
  std::sort(out.begin(), out.end());
}

int ContactIndex::samples() const { return impl_ ? int(impl_->points.rows()) : 0; }
const Points& ContactIndex::points() const {
  static const Points empty;
  return impl_ ? impl_->points : empty;
}
const std::vector<int>& ContactIndex::sampleTriangle() const {
  static const std::vector<int> empty;
  return impl_ ? impl_->tri : empty;
}

}  // namespace lm
