// longmotion — floor path planning for long-term synthesis (beyond the paper,
// which needed every sub-goal typed in by hand): a collision-free route on the WalkableMap,
// sub-goals along it that one 2-second segment can walk, and the end pose for sitting on a
// seat affordance.
//
// Floor points are (x, z) in world metres (FloorXZ). Headings are degrees about +Y, 0 = facing
// +Z, 90 = facing +X, facing direction (sin h, 0, cos h).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "longmotion/scene.h"
#include "longmotion/walkable_map.h"

namespace lm {

using FloorXZ = Eigen::Vector2f;  ///< (x, z) on the floor

struct PlannerOptions {
  /// Clearance cost: a step into a cell whose distance d to the nearest non-walkable cell is
  /// below clearanceRange costs length · (1 + clearanceWeight · (1 − d / clearanceRange)²), so
  /// the route keeps away from furniture and walls where the room allows (the walkable map
  /// already keeps the body radius). 0 = shortest path.
  float clearanceWeight = 2.0f;
  float clearanceRange = 0.5f;  ///< m
  bool shortcut = true;         ///< line-of-sight shortcuts of the grid path
};

struct PlannedPath {
  std::vector<FloorXZ> points;  ///< polyline, points.front() = start, points.back() = end
  float length = 0;             ///< polyline length (m)
  float minClearance = 0;       ///< smallest distance of a path cell to a non-walkable cell (m)
};

/// Plans a route from start to end on the map. A* over the cells, 8-connected (diagonal steps
/// only where both side cells are walkable, so reachability is the map's 4-connected
/// components), step cost = step length × the clearance factor above, Euclidean heuristic;
/// then, with `shortcut`, each run of grid points is replaced by a straight segment when every
/// point along it (sampled every cell / 4) is walkable and no closer to an obstacle than the
/// grid path it replaces (so the shortcut keeps the clearance the cost bought). Deterministic
/// (fixed tie-breaking). Throws lm::Error naming the reason when start or end is not walkable
/// ("start (x, z) is not walkable (inside or within the body radius of an obstacle); the
/// nearest walkable point (x', z') is D m away"), when the map has no walkable cell, or when no
/// path exists ("end (x, z) is not reachable from start (x, z): ...", with the two regions).
PlannedPath planPath(const WalkableMap& map, const FloorXZ& start, const FloorXZ& end,
                     const PlannerOptions& options = {});

struct Subgoal {
  FloorXZ position = FloorXZ::Zero();
  float headingDeg = 0;
};

struct SubgoalOptions {
  /// Arc-length spacing range one 2-second segment walks comfortably (0.5–0.8 m/s).
  float minSpacing = 1.0f, maxSpacing = 1.6f;
  /// Headings follow the path direction over ±this arc length around each sub-goal (m), so a
  /// sub-goal just before a bend already turns into it.
  float headingWindow = 0.25f;
};

/// Sub-goals along a path (the start itself excluded; the last one exactly at the end). The
/// path is cut into N equal arc-length pieces with the smallest N whose piece is ≤ maxSpacing;
/// pieces are then within [minSpacing, maxSpacing] except for lengths in (maxSpacing,
/// 2·minSpacing), which no equal split fits (they get two pieces shorter than minSpacing), and
/// paths shorter than minSpacing (one piece). Heading of each sub-goal: the direction from
/// the path point headingWindow before it to the one headingWindow after it (clamped to the
/// path ends; the last sub-goal faces along the arrival). Throws lm::Error for a path with
/// fewer than 2 points or spacings that are not 0 < min ≤ max.
std::vector<Subgoal> placeSubgoals(const PlannedPath& path, const SubgoalOptions& options = {});

struct SitOptions {
  /// Seated pelvis (projected to the floor) this far behind the seat's front edge, at most the
  /// seat's half depth (the mocap sits 0.10–0.14 m behind it).
  float backFromFront = 0.15f;
  /// Preferred standing point this far in front of the front edge (m); searched outwards to
  /// maxApproach, then sideways, for a walkable cell.
  float approach = 0.40f, maxApproach = 0.90f;
};

struct SitTarget {
  FloorXZ seated = FloorXZ::Zero();    ///< floor point under the seated pelvis
  float headingDeg = 0;                ///< seated facing: the seat's facing, away from the backrest
  float seatHeight = 0;                ///< seat top (y)
  FloorXZ approach = FloorXZ::Zero();  ///< walkable standing point in front of the seat
  float approachHeadingDeg = 0;        ///< standing there with the back to the seat (= headingDeg)
};

/// End pose and approach point for sitting on a Seat affordance (scene.h). The standing point
/// is the first walkable one on the seat's facing axis from `approach` to `maxApproach` in
/// front of the front edge (5 cm steps), then the same distances shifted sideways by up to the
/// seat's half width (nearest offsets first). Throws lm::Error when the affordance is not a
/// seat or no walkable standing point exists in front of it.
SitTarget sitTarget(const Affordance& seat, const WalkableMap& map, const SitOptions& options = {});

}  // namespace lm
