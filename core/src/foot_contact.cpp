// Foot contact labels from joint heights and speeds (foot_contact.h).
#include "longmotion/foot_contact.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lm {

FootRest footRest(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws) {
  BodyParams p;
  p.beta = beta;
  bodyForward(model, p, ws, ForwardOptions{true, false});
  float lowest = ws.vertices.col(1).minCoeff();
  FootRest r;
  r.heel = 0.5f * (ws.joints(7, 1) + ws.joints(8, 1)) - lowest;
  r.toe = 0.5f * (ws.joints(10, 1) + ws.joints(11, 1)) - lowest;
  return r;
}

namespace {

// Fills gaps ≤ maxGap between contact runs, then drops runs < minRun, in one label track.
void cleanTrack(std::vector<std::uint8_t>& on, int maxGap, int minRun) {
  const int F = int(on.size());
  for (int f = 0; f < F;) {
    if (on[size_t(f)]) { ++f; continue; }
    int g = f;
    while (g < F && !on[size_t(g)]) ++g;
    if (f > 0 && g < F && g - f <= maxGap) std::fill(on.begin() + f, on.begin() + g, std::uint8_t(1));
    f = g;
  }
  for (int f = 0; f < F;) {
    if (!on[size_t(f)]) { ++f; continue; }
    int g = f;
    while (g < F && on[size_t(g)]) ++g;
    if (g - f < minRun) std::fill(on.begin() + f, on.begin() + g, std::uint8_t(0));
    f = g;
  }
}

}  // namespace

FootContacts footContactLabels(const std::vector<Points>& joints, float fps, float floorY, const FootRest& rest,
                               const FootContactOptions& o) {
  const std::string what = "foot contacts: ";
  if (joints.empty()) throw Error(what + "no frames");
  if (!(fps > 0) || !std::isfinite(fps)) throw Error(what + "fps must be positive");
  if (!(o.heightM > 0) || !(o.speedMps > 0) || o.maxGapFrames < 0 || o.minRunFrames < 1)
    throw Error(what + "options out of range (height and speed > 0, gap ≥ 0, run ≥ 1)");
  if (!std::isfinite(floorY) || !std::isfinite(rest.heel) || !std::isfinite(rest.toe))
    throw Error(what + "floor or rest heights are not finite");
  const int F = int(joints.size());
  for (int f = 0; f < F; ++f) {
    if (joints[size_t(f)].rows() < 12) throw Error(what + "frame " + std::to_string(f) + " has fewer than 12 joints");
    if (!joints[size_t(f)].topRows(12).allFinite()) throw Error(what + "frame " + std::to_string(f) + " is not finite");
  }
  FootContacts c;
  c.bits.assign(size_t(F), 0);
  std::vector<std::uint8_t> on(static_cast<size_t>(F));
  for (int k = 0; k < kFootPoints; ++k) {
    const int j = kFootPointJoint[size_t(k)];
    const float restH = (k % 2 == 0) ? rest.heel : rest.toe;
    for (int f = 0; f < F; ++f) {
      const int a = std::max(0, f - 1), b = std::min(F - 1, f + 1);
      float speed = 0.f;
      if (b > a) {
        const float dx = joints[size_t(b)](j, 0) - joints[size_t(a)](j, 0);
        const float dz = joints[size_t(b)](j, 2) - joints[size_t(a)](j, 2);
        speed = std::sqrt(dx * dx + dz * dz) * fps / float(b - a);
      }
      const float h = joints[size_t(f)](j, 1) - floorY - restH;
      on[size_t(f)] = (h < o.heightM && speed < o.speedMps) ? 1 : 0;
    }
    cleanTrack(on, o.maxGapFrames, o.minRunFrames);
    for (int f = 0; f < F; ++f)
      if (on[size_t(f)]) c.bits[size_t(f)] |= std::uint8_t(1u << k);
  }
  return c;
}

std::vector<ContactRun> contactRuns(const FootContacts& c) {
  std::vector<ContactRun> runs;
  const int F = c.numFrames();
  for (int k = 0; k < 2; ++k)
    for (int f = 0; f < F;) {
      if (!c.foot(f, k)) { ++f; continue; }
      int g = f;
      while (g < F && c.foot(g, k)) ++g;
      runs.push_back({k, f, g});
      f = g;
    }
  return runs;
}

}  // namespace lm
