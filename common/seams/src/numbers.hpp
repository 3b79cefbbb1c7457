#pragma once
// Small helpers the seam steps share: numbers in messages (medians: deflash/core/median.hpp).
#include <cstdio>
#include <string>

namespace deflash::seams::detail {

// A number for an error message, e.g. format("%g", value).
inline std::string format(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

}  // namespace deflash::seams::detail
