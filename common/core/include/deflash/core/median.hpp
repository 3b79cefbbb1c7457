#pragma once
// The median every library uses (spacings, deviations, thresholds).
#include <algorithm>
#include <cstddef>
#include <vector>

namespace deflash {

// The median: the upper middle value for an even count; 0 for none.
inline double median_of(std::vector<double> values) {
  if (values.empty()) return 0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace deflash
