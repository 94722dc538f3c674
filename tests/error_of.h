// Test helper: the message of the lm::Error that a callable throws.
#pragma once
#include <string>

#include "longmotion/common.h"

namespace testing_errors {

/// What f() throws as lm::Error; "" when it throws none.
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const lm::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace testing_errors
