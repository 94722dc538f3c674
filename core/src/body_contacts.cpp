// Contact vertex sets by region (for the contact term E_cont; replaces PROX's vertex lists). Works for
// any body in SMPL-X form: regions come from the dominant skinning joint of each vertex, its
// rest position relative to the joints and its rest normal (T-pose, facing +Z, palms down).
#include <algorithm>

#include "longmotion/body_model.h"

namespace lm {

std::map<std::string, std::vector<int>> deriveContactParts(const BodyModel& m) {
  const int V = m.numVertices();
  const Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> J = m.jointRegressor * m.vTemplate;
  const Points N = vertexNormals(m.vTemplate, m.faces);
  std::vector<int> dom(V);
  for (int v = 0; v < V; ++v) {
    int best = 0;
    for (int k = 1; k < kMaxInfluences; ++k)
      if (m.skinWeights(v, k) > m.skinWeights(v, best)) best = k;
    dom[v] = m.skinJoints(v, best);
  }
  auto in = [](int j, std::initializer_list<int> set) { return std::find(set.begin(), set.end(), j) != set.end(); };
  auto isHand = [](int j, int side) {
    const int first = side == 0 ? kLeftHandFirst : kRightHandFirst;
    return j == 20 + side || (j >= first && j < first + kHandJoints);
  };
  // lowest point of each foot: soles are the downward-facing vertices near it
  float footLow[2] = {1e9f, 1e9f};
  for (int v = 0; v < V; ++v)
    for (int s = 0; s < 2; ++s)
      if (dom[v] == 7 + s || dom[v] == 10 + s) footLow[s] = std::min(footLow[s], m.vTemplate(v, 1));
  const float hipY = 0.5f * (J(1, 1) + J(2, 1)), kneeY = 0.5f * (J(4, 1) + J(5, 1));
  const float pelvisY = J(0, 1), pelvisZ = J(0, 2), spine3Y = J(9, 1);
  std::map<std::string, std::vector<int>> parts;
  for (const char* name : {"left_foot_sole", "right_foot_sole", "gluteus", "back", "thighs", "left_hand", "right_hand"})
    parts[name];
  for (int v = 0; v < V; ++v) {
    const int j = dom[v];
    const float y = m.vTemplate(v, 1), z = m.vTemplate(v, 2);
    const float ny = N(v, 1), nz = N(v, 2);
    for (int s = 0; s < 2; ++s)
      if ((j == 7 + s || j == 10 + s) && ny < -0.5f && y < footLow[s] + 0.03f)
        parts[s == 0 ? "left_foot_sole" : "right_foot_sole"].push_back(v);
    if (in(j, {0, 1, 2}) && nz < -0.35f && y > hipY - 0.14f && y < pelvisY + 0.04f && z < pelvisZ)
      parts["gluteus"].push_back(v);
    if (in(j, {3, 6, 9}) && nz < -0.5f && y > pelvisY + 0.04f && y < spine3Y + 0.08f) parts["back"].push_back(v);
    if (in(j, {1, 2}) && nz < -0.3f && y < hipY - 0.08f && y > kneeY + 0.06f) parts["thighs"].push_back(v);
    for (int s = 0; s < 2; ++s)
      if (isHand(j, s) && ny < -0.4f) parts[s == 0 ? "left_hand" : "right_hand"].push_back(v);
  }
  return parts;
}

}  // namespace lm
