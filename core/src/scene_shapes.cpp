// Parametric shapes shared by the room generator and the dataset's scene recipes (scene.h).
#include "longmotion/scene.h"

namespace lm {

void appendBoxMesh(const Vec3& lo, const Vec3& hi, std::vector<Vec3>& v, std::vector<Eigen::Vector3i>& f) {
  auto P = [&](int x, int y, int z) { return Vec3(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z()); };
  auto quad = [&](Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const int o = int(v.size());
    v.insert(v.end(), {a, b, c, d});
    f.emplace_back(o, o + 1, o + 2);
    f.emplace_back(o, o + 2, o + 3);
  };
  quad(P(0, 0, 0), P(0, 0, 1), P(0, 1, 1), P(0, 1, 0));
  quad(P(1, 0, 0), P(1, 1, 0), P(1, 1, 1), P(1, 0, 1));
  quad(P(0, 0, 0), P(1, 0, 0), P(1, 0, 1), P(0, 0, 1));
  quad(P(0, 1, 0), P(0, 1, 1), P(1, 1, 1), P(1, 1, 0));
  quad(P(0, 0, 0), P(0, 1, 0), P(1, 1, 0), P(1, 0, 0));
  quad(P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1));
}

}  // namespace lm
