#pragma once
// Small helpers the seam steps share: numbers in messages, medians.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace deflash::seams::detail {

// A number for an error message, e.g. format("%g", value).
inline std::string format(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

// The median (upper one for an even count); 0 for none.
inline double median_of(std::vector<double> values) {
  if (values.empty()) return 0;
  const auto middle = values.begin() + std::ptrdiff_t(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace deflash::seams::detail
