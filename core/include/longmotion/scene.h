// longmotion — scene geometry: one world-space triangle set with per-object ids, and importers
// for GLB/glTF (tinygltf, node transforms applied), OBJ and PLY (ASCII + binary little-endian).
//
// Conventions: metres, +Y up, floor at y = 0 where a scene has one, furniture faces +Z,
// heading degrees about +Y with 0 = +Z and 90 = +X (facing direction (sin h, 0, cos h)).
// A Scene is immutable once built; derived structures (SceneSDF, ContactIndex, WalkableMap) are
// built from it and keep no reference to it unless stated.
#pragma once
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm {

/// A surface a body can use as a goal: the top of a seat (sit) or of a bed (lie).
struct Affordance {
  enum class Kind { Seat, BedTop };
  Kind kind = Kind::Seat;
  Vec3 center = Vec3::Zero();  ///< world position of the top surface centre (y = top height)
  float halfWidth = 0;         ///< half extent along the object's local x (left-right)
  float halfDepth = 0;         ///< half extent along the object's local z (front-back)
  float headingDeg = 0;        ///< the direction a user faces when sitting (bed: the foot end)
  float height() const { return center.y(); }
};

/// One object of a scene: a contiguous range of triangles.
struct SceneObject {
  std::string name;            ///< node / group name (or generator name)
  std::string category;        ///< "chair", "sofa", "bed", "table", "wall", "floor", ... or "" if unknown
  int firstTriangle = 0;
  int triangleCount = 0;
  Vec3 boundsMin = Vec3::Zero(), boundsMax = Vec3::Zero();
  float headingDeg = 0;        ///< yaw of the object's +Z (from the node transform / generator)
  std::vector<Affordance> affordances;
};

/// Triangle soup in world coordinates. faceObject[i] is the index into objects of face i.
struct Scene {
  std::string source;          ///< file name or "room seed N" (used in error messages)
  Points vertices;             ///< V×3
  Faces faces;                 ///< F×3
  std::vector<int> faceObject; ///< F
  std::vector<SceneObject> objects;
  int triangles() const { return static_cast<int>(faces.rows()); }
  /// Axis-aligned bounds of the vertices referenced by faces (zero box if empty).
  void bounds(Vec3& lo, Vec3& hi) const;
  /// Recomputes every object's bounds from its triangles.
  void updateObjectBounds();
  /// Appends another scene's triangles and objects (object ids are offset).
  void append(const Scene& other);
};

/// Import limits (errors name the file): larger files, and scenes with more vertices or
/// triangles, are refused before they exhaust memory.
constexpr std::size_t kMaxSceneFileBytes = std::size_t(512) << 20;  ///< 512 MiB
constexpr std::size_t kMaxSceneVertices = 20'000'000;
constexpr std::size_t kMaxSceneTriangles = 20'000'000;

struct ImportOptions {
  char up = 'y';      ///< 'y': file is +Y up (glTF convention); 'z': file is +Z up → (x, y, z) ↦ (x, z, −y)
  float scale = 1.0f; ///< uniform scale applied after the up conversion (file units → metres)
  std::size_t maxVertices = kMaxSceneVertices;    ///< more is an error ("more than N vertices")
  std::size_t maxTriangles = kMaxSceneTriangles;  ///< more is an error ("more than N triangles")
};

/// Loads a scene by extension (.glb, .gltf, .obj, .ply; case-insensitive).
/// GLB/glTF: every top-level node of the default scene becomes one object (its subtree flattened,
/// node matrices/TRS applied; TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN primitives; textures and
/// images ignored). OBJ: `o`/`g` start objects; polygons are fan-triangulated; negative indices
/// allowed. PLY: ascii / binary_little_endian, vertex x y z (any scalar type), face lists (any
/// polygon → fan). Degenerate (zero-area) triangles are dropped. Object categories are guessed
/// from names (guessCategory) and seat / bed affordances from geometry (detectAffordances).
/// Throws lm::Error "<path>: <reason>" for unreadable, truncated or malformed files, out-of-range
/// indices, unsupported formats, scenes with no triangles, non-finite vertices (NaN, inf, or past
/// the float range after the scale), files over kMaxSceneFileBytes and scenes over the vertex /
/// triangle limits. A .gltf's external buffers must be regular files (not devices or FIFOs).
Scene loadScene(const std::string& path, const ImportOptions& options = {});

/// Same, from bytes in memory; `name` is used for the format (by extension) and in errors.
Scene loadSceneFromMemory(const std::string& bytes, const std::string& name,
                          const ImportOptions& options = {});

/// Category from a name by keyword ("sofa", "couch" → sofa, "chair", "stool", "bench", "bed",
/// "table", "desk", "wall", "floor", ...); "" when nothing matches.
std::string guessCategory(const std::string& name);

/// Fills obj.affordances from its triangles for seat-like (chair, sofa, bench, stool, ottoman,
/// toilet) and bed categories: the exposed top surface (highest upward-facing point per 3 cm cell
/// of the object's local x-z frame) is histogrammed by height within the band (0.25–0.75 m above
/// floorY; stools to 0.95 m; beds 0.2–0.9 m); the 6 cm window with the most area gives the top
/// height (mean) and extent (local frame); facing = the object's heading. Others get none.
void detectAffordances(const Scene& scene, SceneObject& obj, float floorY = 0.0f);

/// Appends the axis-aligned box [lo, hi] as 24 vertices / 12 outward-facing triangles (4 corners
/// per face, so faces stay flat-shaded) to a vertex and face list. Used by the parametric
/// furniture of the room generator and the dataset's scene recipes.
void appendBoxMesh(const Vec3& lo, const Vec3& hi, std::vector<Vec3>& v, std::vector<Eigen::Vector3i>& f);

}  // namespace lm
