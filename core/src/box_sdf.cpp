// Exact SDF of a union of Y-turned boxes and its tape op. Contract in box_sdf.h.
#include "longmotion/box_sdf.h"

#include <cmath>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>

#include "longmotion/rotations.h"

namespace lm {

namespace {
constexpr float kRadPerDeg = 3.14159265358979f / 180.0f;

bool isSeatType(const std::string& type) {
  const std::string cat = type.rfind("distractor_", 0) == 0 ? type.substr(11) : type;
  return cat == "chair" || cat == "sofa" || cat == "bench" || cat == "stool";
}
}  // namespace

std::vector<OrientedBox> recipeBoxes(const SceneRecipe& r) {
  std::vector<OrientedBox> out;
  for (const RecipeObject& o : r.objects) {
    const Mat3 R = rotationY<float>(o.headingDeg * kRadPerDeg);
    OrientedBox b;
    b.center = o.pos + Vec3(0, o.dims.y() / 2, 0);
    b.half = o.dims / 2;
    b.headingDeg = o.headingDeg;
    b.seat = isSeatType(o.type);
    out.push_back(b);
    if (o.backHeight > 0) {
      // recipeScene's backrest slab: local x ∈ ±w/2, y ∈ [0, h + back], z ∈ [−d/2 − 0.08, −d/2]
      OrientedBox s;
      s.center = o.pos + R * Vec3(0, (o.dims.y() + o.backHeight) / 2, -o.dims.z() / 2 - 0.04f);
      s.half = Vec3(o.dims.x() / 2, (o.dims.y() + o.backHeight) / 2, 0.04f);
      s.headingDeg = o.headingDeg;
      out.push_back(s);
    }
  }
  return out;
}

std::vector<OrientedBox> recipeBoxesFromJson(const std::string& json) {
  SceneRecipe r;
  try {
    const nlohmann::json j = nlohmann::json::parse(json);
    for (const auto& x : j.at("objects")) {
      RecipeObject o;
      o.type = x.at("type").get<std::string>();
      for (int i = 0; i < 3; ++i) {
        o.dims[i] = x.at("dims").at(i).get<float>();
        o.pos[i] = x.at("pos").at(i).get<float>();
      }
      o.headingDeg = x.at("heading").get<float>();
      o.backHeight = x.contains("back_height") ? x["back_height"].get<float>() : 0.f;
      r.objects.push_back(o);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("scene recipe: ") + e.what());
  }
  return recipeBoxes(r);
}

OrientedBox boxToCanonical(const OrientedBox& b, const Vec3& origin, float headingDeg) {
  OrientedBox c = b;
  c.center = rotationY<float>(-headingDeg * kRadPerDeg) * (b.center - origin);
  c.headingDeg = b.headingDeg - headingDeg;
  return c;
}

float boxSdf(const OrientedBox& b, const Vec3& p, Vec3* gradient) {
  const Mat3 R = rotationY<float>(b.headingDeg * kRadPerDeg);
  const Vec3 q = R.transpose() * (p - b.center);
  const Vec3 d = q.cwiseAbs() - b.half;
  const Vec3 dpos = d.cwiseMax(0.f);
  const float outside = dpos.norm();
  if (outside > 0) {
    if (gradient) {
      Vec3 g;
      for (int i = 0; i < 3; ++i) g[i] = dpos[i] * (q[i] < 0 ? -1.f : 1.f) / outside;
      *gradient = R * g;
    }
    return outside;
  }
  int axis = 0;
  for (int i = 1; i < 3; ++i)
    if (d[i] > d[axis]) axis = i;
  if (gradient) {
    Vec3 g = Vec3::Zero();
    g[axis] = q[axis] < 0 ? -1.f : 1.f;
    *gradient = R * g;
  }
  return d[axis];
}

float nearestSeatTop(const std::vector<OrientedBox>& boxes, float x, float z) {
  float best = std::numeric_limits<float>::infinity(), top = std::numeric_limits<float>::quiet_NaN();
  for (const OrientedBox& b : boxes) {
    if (!b.seat) continue;
    const Vec3 l = rotationY<float>(-b.headingDeg * kRadPerDeg) * (Vec3(x, b.center.y(), z) - b.center);
    const float dx = std::max(0.f, std::abs(l.x()) - b.half.x()), dz = std::max(0.f, std::abs(l.z()) - b.half.z());
    if (dx * dx + dz * dz < best) best = dx * dx + dz * dz, top = b.center.y() + b.half.y();
  }
  return top;
}

float boxUnionSdf(const std::vector<OrientedBox>& boxes, const Vec3& p, Vec3* gradient, int* which) {
  float best = std::numeric_limits<float>::infinity();
  int arg = -1;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const float s = boxSdf(boxes[i], p, nullptr);
    if (s < best) best = s, arg = int(i);
  }
  if (which) *which = arg;
  if (gradient) {
    if (arg >= 0) boxSdf(boxes[size_t(arg)], p, gradient);
    else gradient->setZero();
  }
  return best;
}

namespace {
struct BoxSdfOp : nn::CustomOp {
  const std::vector<std::vector<OrientedBox>>* boxes;
  std::vector<Vec3> grads;  // saved d sdf / d p per point
  explicit BoxSdfOp(const std::vector<std::vector<OrientedBox>>* b) : boxes(b) {}
  std::string name() const override { return "boxSdf"; }
  void forward(const std::vector<const nn::Tensor*>& in, nn::Tensor& out) override {
    const nn::Tensor& x = *in[0];
    if (x.shape.rank != 3 || x.shape[2] != 3 || int(boxes->size()) != x.shape[0])
      throw Error("boxSdf: points must be [B, N, 3] with one box list per batch row, got " + x.shape.str());
    const int B = x.shape[0], N = x.shape[1];
    out.resize(nn::Shape{B, N});
    grads.resize(size_t(B) * N);
    for (int b = 0; b < B; ++b)
      for (int n = 0; n < N; ++n) {
        const float* p = x.ptr() + (size_t(b) * N + n) * 3;
        Vec3 g;
        const float s = boxUnionSdf((*boxes)[size_t(b)], Vec3(p[0], p[1], p[2]), &g);
        // no boxes: treat as far outside (no penetration, no pull)
        out.ptr()[size_t(b) * N + n] = std::isfinite(s) ? s : 1e3f;
        grads[size_t(b) * N + n] = std::isfinite(s) ? g : Vec3::Zero();
      }
  }
  void backward(const std::vector<const nn::Tensor*>&, const nn::Tensor&, const nn::Tensor& dOut,
                const std::vector<nn::Tensor*>& dIn) override {
    if (!dIn[0]) return;
    float* g = dIn[0]->ptr();
    for (size_t i = 0; i < grads.size(); ++i) {
      const float s = dOut.ptr()[i];
      g[3 * i] += s * grads[i].x();
      g[3 * i + 1] += s * grads[i].y();
      g[3 * i + 2] += s * grads[i].z();
    }
  }
};
}  // namespace

nn::Var boxSdfOp(nn::Tape& t, nn::Var points, const std::vector<std::vector<OrientedBox>>& boxes) {
  return t.custom(std::make_shared<BoxSdfOp>(&boxes), {points});
}

}  // namespace lm
