#include "longmotion/common.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace lm {

std::string defaultDataPath() {
  const char* env = std::getenv("LONGMOTION_DATA");
  if (env && *env) return env;
  return "../shared/data";
}

std::string formatFixed(double v, int prec) {
  if (!std::isfinite(v)) return "–";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace lm
