// longmotion — point crops for the PointNet encoders: a fixed number of scene
// surface points inside a box around a query region, in the canonical frame.
//
// Canonical frame: origin at a floor point (the start pelvis projected to the floor), yaw rotated
// so that the heading direction (sin h, 0, cos h) becomes +Z: p_c = R_y(−h) (p − origin).
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "longmotion/contact_index.h"

namespace lm {

struct CropSpec {
  Vec3 origin = Vec3::Zero();   ///< canonical origin (x, floor y, z)
  float headingDeg = 0;         ///< heading that maps to +Z
  Vec3 boxMin{-1.5f, -0.1f, -1.5f};  ///< crop box in the canonical frame
  Vec3 boxMax{1.5f, 2.0f, 1.5f};
  int count = 2048;             ///< points returned (fixed)
};

/// World → canonical and back.
Vec3 toCanonical(const Vec3& p, const Vec3& origin, float headingDeg);
Vec3 fromCanonical(const Vec3& c, const Vec3& origin, float headingDeg);

/// A crop box spanning a segment: canonical frame of the start (floor point, heading), box
/// covering the start and the end floor points with `margin` around them, y from −0.1 to 2.0 m.
CropSpec cropForSegment(const Vec3& startFloor, float startHeadingDeg, const Vec3& endFloor, float margin = 1.0f,
                        int count = 2048);

/// Reusable buffers for cropPoints (no allocation once warmed up).
struct CropWorkspace {
  std::vector<std::uint64_t> marks;  ///< samples within the box's sphere (ContactIndex::radiusMarks)
  std::vector<std::uint32_t> inside;
};

/// Fills out (count × 3, canonical frame) with surface samples of the index inside the box:
/// distinct samples chosen uniformly when enough exist, else all of them plus uniform repeats;
/// all zeros when the box holds none. Returns the number of distinct samples inside the box.
/// Deterministic: same index, spec and seed → same points.
int cropPoints(const ContactIndex& index, const CropSpec& spec, std::uint64_t seed, CropWorkspace& ws, Points& out);

}  // namespace lm
