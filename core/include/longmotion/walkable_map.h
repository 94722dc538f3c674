// longmotion — WalkableMap: where a standing body fits on the floor (planner input).
//
// Floor cells (default 5 cm) over the SDF's x-z extent. A cell is walkable when a vertical
// stack of spheres of radius `radius` from just above the floor (floorY + radius + 2 cm) up to
// `height` is free in the SDF (distance ≥ radius at every sphere centre, spaced ≤ radius / 2),
// and, for rooms, the cell lies in the floor footprint. Cells are grouped into 4-connected
// components.
#pragma once
#include <vector>

#include "longmotion/scene_sdf.h"

namespace lm {

struct WalkableOptions {
  float cell = 0.05f;    ///< cell edge (m)
  float radius = 0.2f;   ///< body radius (m)
  float height = 1.7f;   ///< body height above the floor (m)
};

class WalkableMap {
 public:
  WalkableMap() = default;
  /// Builds the map from an SDF (uses sdf.floorY() as the floor).
  static WalkableMap build(const SceneSDF& sdf, const WalkableOptions& options = {});

  int nx() const { return nx_; }
  int nz() const { return nz_; }
  float cell() const { return cell_; }
  float x0() const { return x0_; }  ///< x of the min corner of cell (0, ·)
  float z0() const { return z0_; }
  float floorY() const { return floorY_; }
  bool walkable(int i, int k) const { return walk_[size_t(i) + size_t(nx_) * size_t(k)] != 0; }
  /// Component id of cell (i, k) (−1 when not walkable); components are numbered by size, 0 largest.
  int component(int i, int k) const { return comp_[size_t(i) + size_t(nx_) * size_t(k)]; }
  int components() const { return int(compCells_.size()); }
  int componentCells(int c) const { return compCells_[size_t(c)]; }
  /// Walkable area (m²), all components.
  double area() const { return double(walkCells_) * double(cell_) * double(cell_); }
  /// Is the floor point (x, z) on a walkable cell?
  bool walkableAt(float x, float z) const;
  /// Centre of the walkable cell nearest to (x, z) (exact 2D nearest by cell centres) in *out;
  /// false when no cell is walkable.
  bool nearestWalkable(float x, float z, float& outX, float& outZ) const;
  /// Component of the cell holding (x, z), −1 when outside or not walkable.
  int componentAt(float x, float z) const;

 private:
  int nx_ = 0, nz_ = 0;
  float cell_ = 0.05f, x0_ = 0, z0_ = 0, floorY_ = 0;
  std::vector<unsigned char> walk_;
  std::vector<int> comp_;
  std::vector<int> nearest_;  ///< per cell: index of the nearest walkable cell (−1 if none)
  std::vector<int> compCells_;
  long walkCells_ = 0;
};

}  // namespace lm
