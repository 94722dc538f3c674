// longmotion — SMPL-X .npz → BodyModel.
#pragma once
#include <string>

#include "longmotion/body_model.h"
#include "longmotion/npz.h"

namespace lm {

/// Loads a user-supplied SMPL-X model (SMPLX_NEUTRAL.npz etc.): v_template, f, shapedirs (first
/// 10 shape components kept), posedirs (optional), J_regressor, weights (pruned to the 4 largest
/// per vertex and renormalized), kintree_table (checked against the SMPL-X tree),
/// hands_components{l,r} (top 12 rows), hands_mean{l,r}. Contact parts derived by region.
/// Throws lm::Error("<path>: reason") for a non-zip, missing members or wrong shapes.
BodyModel loadSmplx(const std::string& path);
BodyModel loadSmplxFromArrays(const std::map<std::string, NpyArray>& arrays, const std::string& what);

}  // namespace lm
