// longmotion — shared basic types and the error type.
//
// Conventions: metres, seconds, right-handed, +Y up, the rest body faces +Z,
// 30 fps inside, float32 in the core. Row-major N×3 point arrays so xyz are contiguous
// (the layout glTF buffers and typed arrays use).
#pragma once
#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace lm {

using Vec3 = Eigen::Vector3f;
using Mat3 = Eigen::Matrix3f;
using Vec6 = Eigen::Matrix<float, 6, 1>;
using Vec3d = Eigen::Vector3d;
using Mat3d = Eigen::Matrix3d;
/// N×3 row-major float points (vertices, joints, normals).
using Points = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// N×3 row-major triangle indices.
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// The one exception type the core throws for bad input. what() is a single line that names
/// the input and the reason; the CLI prints it as "longmotion: error: <what>" and exits 2.
struct Error : std::runtime_error {
  explicit Error(const std::string& msg) : std::runtime_error(msg) {}
};

/// Data path: $LONGMOTION_DATA if set, else "../shared/data" (relative to the working dir).
std::string defaultDataPath();

/// v with `prec` decimals ("%.*f") for report tables; "–" when v is not finite.
std::string formatFixed(double v, int prec);

}  // namespace lm
