// longmotion — top-view floor plan of a scene (x to the right, +z downwards, seen from above).
//
// Colours: near-black = outside the room (room rule); dark grey = solid at 1 m above the floor
// (walls, tall furniture); off-white = floor; green = walkable (largest component), yellow =
// walkable but in a smaller component; furniture footprints filled by category (orange seats,
// blue beds, brown tables, violet storage, grey other); seat tops outlined red and bed tops
// outlined blue, each with a line towards its facing; a 1 m scale bar at the bottom left.
#pragma once
#include "longmotion/png_write.h"
#include "longmotion/scene.h"
#include "longmotion/scene_sdf.h"
#include "longmotion/walkable_map.h"

namespace lm {

/// Renders the plan at pxPerMetre over the SDF's x-z extent.
RgbImage renderTopView(const Scene& scene, const SceneSDF& sdf, const WalkableMap& walk, float pxPerMetre = 50.0f);

}  // namespace lm
