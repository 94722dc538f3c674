#include "longmotion/common.h"

#include <cstdlib>

namespace lm {

std::string defaultDataPath() {
  const char* env = std::getenv("LONGMOTION_DATA");
  if (env && *env) return env;
  return "../shared/data";
}

}  // namespace lm
