// longmotion — SceneSDF: signed distance field of a scene on a voxel grid.
//
// Values live at voxel centres origin + (i + ½, j + ½, k + ½)·voxel; x is the fastest index.
// Distances are exact (point–triangle) for every voxel within bandVoxels (default 2) of the
// surface; farther out each voxel takes the exact distance to the closest triangle of its nearest
// near-surface voxel (3D Euclidean distance transform of the voxels within 0.87 voxel of the
// surface, Felzenszwalb–Huttenlocher, with argmin): exact for planes, within one voxel in general.
//
// Sign (negative = inside / solid), robust to open meshes, overlapping parts and single-sided walls:
//  1. Room rule: if the scene has a floor (an upward-facing level within 0.15 m of the bottom that
//     covers ≥ 50 % of a footprint of ≥ 2 m²), columns outside the floor's footprint (holes filled;
//     "outside the walls") and voxels below the floor level are inside. The footprint's edge acts
//     as a wall even where the mesh has none (doorways, windows, open tops): above the floor,
//     distances are capped by the horizontal distance to that edge, so the field stays continuous.
//  2. Voxels farther than half a voxel from the surface form 6-connected regions that cannot cross
//     the surface. Each voxel casts 6 axis rays; a ray whose first hit is a back face votes inside, a
//     front face outside, an escaping ray abstains; coincident crossings of opposite facing (faces
//     shared by touching parts) cancel. A region takes its majority vote (regions touching the grid
//     border are outside unless the room rule applies); a voxel with ≥ 4 inside votes and ≤ 1
//     outside vote is inside regardless (shells with holes, e.g. open-bottomed furniture).
//  3. Voxels nearer than half a voxel take the majority label of their closest triangle's side.
// Single-sided surfaces are read with their front side as "free" (walls face the room).
// Build: std::thread workers (options.threads; one under emscripten); memory ≈ 14 bytes per voxel
// while building, 4 bytes per voxel kept.
#pragma once
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "longmotion/scene.h"

namespace lm {

struct SdfOptions {
  float voxel = 0.02f;          ///< voxel edge (m)
  float margin = 0.10f;         ///< grid bounds = scene box + margin on every side
  float bandVoxels = 2.0f;      ///< exact-distance band half width, in voxels (≥ 1)
  std::size_t maxBytes = std::size_t(1) << 30;  ///< budget for build memory (grid + temporaries)
  int threads = 2;              ///< 1 = single-threaded path (always used under emscripten)
  enum class Room { Auto, Yes, No } room = Room::Auto;  ///< room rule of the sign (see above)
};

/// Immutable SDF grid. Lookups are const, thread-safe and allocation-free.
class SceneSDF {
 public:
  SceneSDF() = default;
  /// Builds the field. Throws lm::Error naming scene.source for an empty scene, a non-positive
  /// voxel, or a grid whose build memory would exceed options.maxBytes (the message says how much
  /// it needs and suggests a larger voxel).
  static SceneSDF build(const Scene& scene, const SdfOptions& options = {});

  /// Build memory (bytes) the grid for these bounds would need; used for the budget check.
  static std::size_t estimateBytes(const Vec3& lo, const Vec3& hi, const SdfOptions& options);

  /// Trilinear signed distance at p (m). Outside the grid the point is clamped to the grid box and
  /// the distance to the box is added (keeps the sign, grows with distance).
  float distance(const Vec3& p) const;
  /// Trilinear signed distance and its analytic gradient (d distance / d p) at p.
  float distance(const Vec3& p, Vec3& gradient) const;
  /// Value at voxel (i, j, k) (no bounds check).
  float at(int i, int j, int k) const { return data_.get()[index(i, j, k)]; }

  float voxel() const { return voxel_; }
  const Vec3& origin() const { return origin_; }       ///< min corner of the grid box
  int nx() const { return dims_[0]; }
  int ny() const { return dims_[1]; }
  int nz() const { return dims_[2]; }
  double buildSeconds() const { return buildSeconds_; }
  bool isRoom() const { return room_; }                ///< the room rule was applied
  float floorY() const { return floorY_; }             ///< floor level (room) or scene min y
  /// Room footprint on the x-z voxel columns (nx × nz, x fastest); empty when not a room.
  const std::vector<unsigned char>& footprint() const { return footprint_; }
  /// nx·ny·nz values, x fastest (shared, immutable; copies of a SceneSDF share it).
  const float* data() const { return data_.get(); }
  std::size_t size() const { return count_; }

 private:
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims_[0]) * (std::size_t(j) + std::size_t(dims_[1]) * std::size_t(k));
  }
  std::shared_ptr<const float> data_;
  std::size_t count_ = 0;
  std::vector<unsigned char> footprint_;
  Vec3 origin_ = Vec3::Zero();
  float voxel_ = 0.02f;
  int dims_[3] = {0, 0, 0};
  double buildSeconds_ = 0;
  bool room_ = false;
  float floorY_ = 0;
};

/// Exact unsigned distance from p to triangle (a, b, c); closest point in *closest if given.
float pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                            Vec3* closest = nullptr);

}  // namespace lm
