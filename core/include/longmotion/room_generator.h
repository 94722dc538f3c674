// longmotion — RoomGenerator: seeded rectangular rooms with furniture.
//
// A room spans x ∈ [0, width], z ∈ [0, depth] (interior), floor top at y = 0 (a 0.1 m slab under
// the whole room including the walls), walls 0.1 m thick outside the interior, 2.6 m high, one
// door gap (0.9 m × 2.1 m). Furniture (chairs, sofas, beds, tables, coffee tables, benches,
// stools) is placed without overlaps; every seat and bed keeps a free approach zone, and every
// placement is rejected that would disconnect the door from any approach zone for a body of
// radius 0.22 m on a 5 cm grid (walkable corridors).
// Furniture comes from the furniture library (<data>/scenes/furniture/manifest.tsv: manifest
// scales, furniture faces +Z) when a library directory is given, else from parametric models
// built here (seat, back, legs, mattress boxes with real dimensions). Every furniture object
// records its category and affordances (seat top: height, extent, facing; bed top).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "longmotion/scene.h"

namespace lm {

struct RoomOptions {
  std::uint64_t seed = 1;
  /// Furniture library directory (the folder holding manifest.tsv, e.g.
  /// <data>/scenes/furniture); empty = parametric furniture.
  std::string furnitureDir;
  float minSize = 3.0f, maxSize = 8.0f;  ///< room side range (m)
  float bodyRadius = 0.22f;              ///< corridor clearance used for the connectivity check
};

struct GeneratedRoom {
  Scene scene;
  float width = 0, depth = 0;      ///< interior extent along x and z
  Vec3 doorCenter = Vec3::Zero();  ///< centre of the door gap on the floor
  float doorWidth = 0.9f;
  int doorWall = 0;                ///< 0: z = 0, 1: x = width, 2: z = depth, 3: x = 0
  /// Floor points (y = 0) that must be mutually reachable: the point inside the door first, then
  /// one in front of every seat and beside every bed.
  std::vector<Vec3> targets;
  bool libraryFurniture = false;
};

/// Generates a room. Same options → same room (bit-identical on the same build). Throws lm::Error
/// if the furniture library is given but unreadable, or the size range is outside [2, 20] m.
GeneratedRoom generateRoom(const RoomOptions& options);

}  // namespace lm
