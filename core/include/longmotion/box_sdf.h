// longmotion — exact signed distance of a union of boxes turned about +Y, and its tape op.
//
// The training scenes are scene recipes (dataset.h): floor slab, walls, seats, platforms and
// distractors, all boxes. Their exact SDF costs a few flops per box, so the penetration and
// contact terms of SubgoalCVAE training run in the graph without a voxel grid per
// sample (332 recipes × ~40 MB would not fit).
#pragma once
#include <algorithm>
#include <vector>

#include "longmotion/common.h"
#include "longmotion/dataset.h"
#include "longmotion/nn/tape.h"

namespace lm {

struct OrientedBox {
  Vec3 center = Vec3::Zero();
  Vec3 half = Vec3::Zero();   ///< half extents in the box frame
  float headingDeg = 0;       ///< box frame = rotationY(heading) about the centre
  bool seat = false;          ///< the top of a chair / sofa / bench / stool block
};

/// Boxes of a recipe exactly as recipeScene() builds them (seat block + backrest slab).
std::vector<OrientedBox> recipeBoxes(const SceneRecipe& r);
/// Same from the recipe JSON stored in a dataset (recipeToJson). Throws lm::Error on bad JSON.
std::vector<OrientedBox> recipeBoxesFromJson(const std::string& json);

/// Box moved into a canonical frame (p_c = R_y(−h)(p − origin); scene_crops.h).
OrientedBox boxToCanonical(const OrientedBox& b, const Vec3& origin, float headingDeg);

/// Signed distance of p to one box (negative inside) and its gradient (unit length except on
/// the medial set, where one valid subgradient is chosen).
float boxSdf(const OrientedBox& b, const Vec3& p, Vec3* gradient = nullptr);
/// Union: min over boxes (+inf and zero gradient for an empty list). `which` receives the argmin.
float boxUnionSdf(const std::vector<OrientedBox>& boxes, const Vec3& p, Vec3* gradient = nullptr, int* which = nullptr);

/// The SDF of a recipe scene: its boxes and the floor plane y = 0 (the recipe's world, and every
/// canonical frame, stand on it). What the scene probes read in training and eval recon scores.
inline float recipeSceneSdf(const std::vector<OrientedBox>& boxes, const Vec3& p) {
  return std::min(p.y(), boxUnionSdf(boxes, p));
}

/// Top (centre.y + half.y) of the seat box (OrientedBox::seat) whose footprint is horizontally
/// nearest (x, z) — a recipe can hold several seats and distractors; NaN when it has none.
float nearestSeatTop(const std::vector<OrientedBox>& boxes, float x, float z);

/// Tape op: points [B, N, 3] → SDF [B, N] of the union boxes[b] for batch row b (boxes.size() == B).
/// Gradient d sdf / d point from boxUnionSdf.
nn::Var boxSdfOp(nn::Tape& t, nn::Var points, const std::vector<std::vector<OrientedBox>>& boxes);

}  // namespace lm
