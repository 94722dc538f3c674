// longmotion — the procedural default body ("mannequin").
//
// Built by our code, deterministically, with no external data: the 55-joint SMPL-X tree on the
// symmetrized reference skeleton (feet on y = 0, pelvis 0.95 m up, facing +Z, T-pose); a smooth
// closed skin extracted from a smooth union of ellipsoids, tapered capsules and rounded boxes
// (marching tetrahedra → every edge in exactly two triangles), smoothed and projected back onto
// the implicit surface; smooth skinning weights (≤ 4 influences); a joint regressor that
// reproduces the skeleton exactly at β = 0; 10 linear shape components; a 12-per-hand finger
// basis with a relaxed mean; named contact vertex sets. The hand is a mitten (fingers fused into
// one paddle, separate thumb) because the 3k–12k vertex budget cannot resolve 2 cm fingers; the
// finger joints still curl it.
#pragma once
#include <array>
#include <string>

#include "longmotion/body_model.h"

namespace lm {

/// The reference rest skeleton (β = 0) the mannequin is built on: symmetrized SMPL-X neutral
/// bone vectors for the 22 body joints, plus our own finger, jaw and eye
/// offsets. Metres, floor at y = 0.
const std::array<Vec3, kJoints>& mannequinReferenceJoints();

/// Meaning of each shape component (for --help and reports): "stature", "girth", ...
extern const std::array<const char*, kBetas> kMannequinShapeNames;

/// Builds the mannequin (≈ 0.2 s). Deterministic: same bits on the same build.
BodyModel buildMannequin();

/// Mesh statistics used by tests and `inspect body`.
struct MeshTopology {
  bool closed = false;          ///< every undirected edge in exactly two triangles
  bool oriented = false;        ///< every directed edge exactly once (consistent winding)
  int components = 0;           ///< connected components over faces
  int boundaryEdges = 0, nonManifoldEdges = 0;
  double volume = 0;            ///< signed volume (> 0 for outward normals)
};
MeshTopology meshTopology(const Points& vertices, const Faces& faces);

}  // namespace lm
