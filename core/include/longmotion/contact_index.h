// longmotion — ContactIndex: nearest scene surface point queries for the contact term.
//
// Area-uniform surface samples (expected one per spacing² of area, seeded, stratified per triangle)
// in a nanoflann 1.4 KD-tree. Queries are const, thread-safe and allocation-free.
#pragma once
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "longmotion/scene.h"

namespace lm {

struct ContactOptions {
  float spacing = 0.01f;             ///< sample spacing (m): expected area per sample = spacing²
  std::uint64_t seed = 1;            ///< sampling seed (same scene + seed → same samples)
  std::size_t maxSamples = 8000000;  ///< budget; exceeding it is an lm::Error naming the scene
  int threads = 2;                   ///< tree build workers (1 under emscripten); same tree for any value
};

struct ContactHit {
  Vec3 point = Vec3::Zero();  ///< nearest sample (nearest()) or exact surface point (nearestSurface())
  float distance = 0;         ///< |query − point|
  int sample = -1;            ///< index of the nearest sample
  int triangle = -1;          ///< triangle the sample lies on
  int object = -1;            ///< scene object of that triangle
};

class ContactIndex {
 public:
  ContactIndex() = default;
  /// Samples the surface and builds the tree. Throws lm::Error for an empty scene, a
  /// non-positive spacing, or more than options.maxSamples samples.
  static ContactIndex build(const Scene& scene, const ContactOptions& options = {});

  /// Nearest surface sample to q (distance within ~spacing of the true surface distance).
  ContactHit nearest(const Vec3& q) const;
  /// Nearest sample, then the exact closest point on that sample's triangle: an upper bound of
  /// the true surface distance that is exact whenever the nearest sample lies on the closest
  /// triangle (the usual case).
  ContactHit nearestSurface(const Vec3& q) const;
  /// The same with a hint (a sample index, e.g. the previous answer for a point that moved a
  /// little): its distance bounds the search, which then visits few nodes. Same nearest distance;
  /// on an exact tie the hint is kept. hint < 0 = no hint.
  ContactHit nearest(const Vec3& q, int hint) const;
  ContactHit nearestSurface(const Vec3& q, int hint) const;
  /// Marks the samples within radius r of q (squared distance < r², as radius()): bit i of
  /// `bits` (⌈samples()/64⌉ words, cleared first and reused) is set for sample i, so scanning
  /// the words gives the samples in index order without sorting.
  void radiusMarks(const Vec3& q, float r, std::vector<std::uint64_t>& bits) const;
  /// All samples within radius r of q, as (sample index, squared distance), sorted by index.
  /// `out` is cleared and reused (keeps its capacity).
  void radius(const Vec3& q, float r, std::vector<std::pair<std::uint32_t, float>>& out) const;

  int samples() const;
  const Points& points() const;             ///< samples × 3
  const std::vector<int>& sampleTriangle() const;
  double buildSeconds() const { return buildSeconds_; }
  float spacing() const { return spacing_; }

  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
  double buildSeconds_ = 0;
  float spacing_ = 0.01f;
};

}  // namespace lm
