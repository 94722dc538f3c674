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
/// nanoflann 1.4's divideTree()/middleSplit_()/planeSplit() re-done on a contiguous copy of the
/// points (x, y, z, sample id): the same comparisons and swaps, hence the same tree and the same
/// vAcc permutation, without the indirect gathers through vAcc and without middleSplit_'s second
/// min/max pass over the cut dimension.
struct BuildPt {
  float p[3];
  uint32_t id;
};
using Node = Tree::Node;
using BBox = Tree::BoundingBox;
using Offset = Tree::Offset;

void minMax(const BuildPt* A, Offset count, int d, float& lo, float& hi) {
  lo = A[0].p[d];
  hi = lo;
  for (Offset i = 1; i < count; ++i) {
    const float v = A[i].p[d];
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
}

void planeSplit(BuildPt* A, const Offset count, int cutfeat, float cutval, Offset& lim1, Offset& lim2) {
  Offset left = 0, right = count - 1;
  for (;;) {
    while (left <= right && A[left].p[cutfeat] < cutval) ++left;
    while (right && left <= right && A[right].p[cutfeat] >= cutval) --right;
    if (left > right || !right) break;
    std::swap(A[left], A[right]);
    ++left;
    --right;
  }
  lim1 = left;
  right = count - 1;
  for (;;) {
    while (left <= right && A[left].p[cutfeat] <= cutval) ++left;
    while (right && left <= right && A[right].p[cutfeat] > cutval) --right;
    if (left > right || !right) break;
    std::swap(A[left], A[right]);
    ++left;
    --right;
  }
  lim2 = left;
}

void middleSplit(BuildPt* A, Offset count, Offset& index, int& cutfeat, float& cutval, const BBox& bbox) {
  const float EPS = 0.00001f;
  float max_span = bbox[0].high - bbox[0].low;
  for (int i = 1; i < 3; ++i) max_span = std::max(max_span, bbox[size_t(i)].high - bbox[size_t(i)].low);
  float max_spread = -1, cutMin = 0, cutMax = 0;
  cutfeat = 0;
  for (int i = 0; i < 3; ++i) {
    const float span = bbox[size_t(i)].high - bbox[size_t(i)].low;
    if (span > (1 - EPS) * max_span) {
      float mn, mx;
      minMax(A, count, i, mn, mx);
      const float spread = mx - mn;
      if (spread > max_spread) {
        cutfeat = i;
        max_spread = spread;
        cutMin = mn;
        cutMax = mx;
      }
    }
  }
  const float split_val = (bbox[size_t(cutfeat)].low + bbox[size_t(cutfeat)].high) / 2;
  if (split_val < cutMin) cutval = cutMin;
  else if (split_val > cutMax) cutval = cutMax;
  else cutval = split_val;
  Offset lim1, lim2;
  planeSplit(A, count, cutfeat, cutval, lim1, lim2);
  if (lim1 > count / 2) index = lim1;
  else if (lim2 < count / 2) index = lim2;
  else index = count / 2;
}

Node* divideTree(Tree& pool, BuildPt* A, Offset leafMax, const Offset left, const Offset right, BBox& bbox);

/// Internal node over [left, right) once split at left + idx: children (the second one built by
/// `second` when given), then the node's cut values and bbox as divideTree sets them.
template <class Second>
Node* splitNode(Tree& pool, BuildPt* A, Offset left, Offset right, BBox& bbox, Second&& second) {
  Node* node = pool.pool.template allocate<Node>();
  Offset idx;
  int cutfeat;
  float cutval;
  middleSplit(A + left, right - left, idx, cutfeat, cutval, bbox);
  node->node_type.sub.divfeat = cutfeat;
  BBox lb(bbox), rb(bbox);
  lb[size_t(cutfeat)].high = cutval;
  rb[size_t(cutfeat)].low = cutval;
  second(node, left, left + idx, lb, left + idx, right, rb);
  node->node_type.sub.divlow = lb[size_t(cutfeat)].high;
  node->node_type.sub.divhigh = rb[size_t(cutfeat)].low;
  for (size_t i = 0; i < 3; ++i) {
    bbox[i].low = std::min(lb[i].low, rb[i].low);
    bbox[i].high = std::max(lb[i].high, rb[i].high);
  }
  return node;
}

Node* divideTree(Tree& pool, BuildPt* A, Offset leafMax, const Offset left, const Offset right, BBox& bbox) {
  if (right - left <= leafMax) {
    Node* node = pool.pool.template allocate<Node>();
    node->child1 = node->child2 = nullptr;
    node->node_type.lr.left = left;
    node->node_type.lr.right = right;
    for (size_t i = 0; i < 3; ++i) bbox[i].low = bbox[i].high = A[left].p[i];
    for (Offset k = left + 1; k < right; ++k)
      for (size_t i = 0; i < 3; ++i) {
        if (bbox[i].low > A[k].p[i]) bbox[i].low = A[k].p[i];
        if (bbox[i].high < A[k].p[i]) bbox[i].high = A[k].p[i];
      }
    return node;
  }
  return splitNode(pool, A, left, right, bbox,
                   [&](Node* node, Offset l0, Offset r0, BBox& lb, Offset l1, Offset r1, BBox& rb) {
                     node->child1 = divideTree(pool, A, leafMax, l0, r0, lb);
                     node->child2 = divideTree(pool, A, leafMax, l1, r1, rb);
                   });
}

/// Tree::buildIndex() equivalent; below the root split the two subtrees are built concurrently
/// (the helper tree's pool owns the second subtree's nodes).
void buildTree(ContactIndex::Impl& impl, int threads) {
  const nanoflann::KDTreeSingleIndexAdaptorParams params(16, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex);
  impl.tree = std::make_unique<Tree>(3, impl.cloud, params);
  Tree& T = *impl.tree;
  const Offset n = impl.cloud.kdtree_get_point_count();
  T.m_size = n;
  T.m_size_at_index_build = n;
  T.vAcc.resize(n);
  if (n == 0) return;
  std::vector<BuildPt> A(n);
  const float* P = impl.points.data();
  BBox& bb = T.root_bbox;
  for (size_t d = 0; d < 3; ++d) bb[d].low = bb[d].high = P[d];
  for (Offset i = 0; i < n; ++i) {
    BuildPt& q = A[i];
    for (size_t d = 0; d < 3; ++d) {
      const float v = P[3 * i + d];
      q.p[d] = v;
      if (v < bb[d].low) bb[d].low = v;
      if (v > bb[d].high) bb[d].high = v;
    }
    q.id = uint32_t(i);
  }
  const Offset leafMax = T.m_leaf_max_size;
#ifdef __EMSCRIPTEN__
  threads = 1;
#endif
  if (threads <= 1 || n <= 2 * leafMax) {
    T.root_node = divideTree(T, A.data(), leafMax, 0, n, bb);
  } else {
    impl.helper = std::make_unique<Tree>(3, impl.cloud, params);
    Tree& H = *impl.helper;
    T.root_node = splitNode(T, A.data(), 0, n, bb,
                            [&](Node* node, Offset l0, Offset r0, BBox& lb, Offset l1, Offset r1, BBox& rb) {
                              detail::parallelFor(2, 2, [&](int b, int, int) {
                                if (b == 0) node->child1 = divideTree(T, A.data(), leafMax, l0, r0, lb);
                                else node->child2 = divideTree(H, A.data(), leafMax, l1, r1, rb);
                              });
                            });
  }
  for (Offset i = 0; i < n; ++i) T.vAcc[i] = A[i].id;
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
  float* P = impl->points.data();  // row-major samples × 3
  int* triOut = impl->tri.data();
  const detail::PreparedTri* tp = impl->tris.data();
  const int* cnt = count.data();
  for (int f = 0; f < F; ++f) {
    const detail::PreparedTri t = tp[f];
    for (int c = 0; c < cnt[f]; ++c) {
      double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
      const float v = float(r1 * (1 - r2)), w = float(r1 * r2);
      P[0] = t.ax + v * t.bx + w * t.cx;
      P[1] = t.ay + v * t.by + w * t.cy;
      P[2] = t.az + v * t.bz + w * t.cz;
      P += 3;
      *triOut++ = f;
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

ContactHit ContactIndex::nearest(const Vec3& q) const { return nearest(q, -1); }

ContactHit ContactIndex::nearest(const Vec3& q, int hint) const {
  ContactHit h;
  if (!impl_) return h;
  uint32_t idx = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float, uint32_t> rs(1);
  rs.init(&idx, &d2);
  if (hint >= 0 && hint < int(impl_->points.rows())) {
    // the hint's distance bounds the search (nanoflann prunes by worstDist()): only strictly
    // closer samples replace it
    idx = uint32_t(hint);
    d2 = (impl_->points.row(hint).transpose() - q).squaredNorm();
  }
  const float qq[3] = {q.x(), q.y(), q.z()};
  impl_->tree->findNeighbors(rs, qq, nanoflann::SearchParams(32, 0.0f, false));
  h.sample = int(idx);
  h.point = impl_->points.row(idx).transpose();
  h.distance = std::sqrt(d2);
  h.triangle = impl_->tri[idx];
  h.object = impl_->faceObject.empty() ? -1 : impl_->faceObject[size_t(h.triangle)];
  return h;
}

ContactHit ContactIndex::nearestSurface(const Vec3& q) const { return nearestSurface(q, -1); }

ContactHit ContactIndex::nearestSurface(const Vec3& q, int hint) const {
  ContactHit h = nearest(q, hint);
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

namespace {
// nanoflann result set that sets one bit per sample within the radius (RadiusResultSet's test).
struct MarkResultSet {
  float radius;
  std::uint64_t* bits;
  std::size_t count = 0;
  void init() {}
  std::size_t size() const { return count; }
  bool full() const { return true; }
  bool addPoint(float dist, uint32_t index) {
    if (dist < radius) bits[index >> 6] |= std::uint64_t(1) << (index & 63), ++count;
    return true;
  }
  float worstDist() const { return radius; }
};
}  // namespace

void ContactIndex::radiusMarks(const Vec3& q, float r, std::vector<std::uint64_t>& bits) const {
  const std::size_t n = impl_ ? std::size_t(impl_->points.rows()) : 0;
  bits.assign((n + 63) / 64, 0);
  if (!impl_) return;
  MarkResultSet rs{r * r, bits.data()};
  const float qq[3] = {q.x(), q.y(), q.z()};
  impl_->tree->findNeighbors(rs, qq, nanoflann::SearchParams(32, 0.0f, false));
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
