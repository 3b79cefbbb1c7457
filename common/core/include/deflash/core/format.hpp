#pragma once
// Numbers in messages for people: the same spelling in every library's errors and summaries.
#include <cstdio>
#include <sstream>
#include <string>

namespace deflash {

// Six significant digits, no trailing zeros: "0.25", "1.5e-07", "600000".
inline std::string format_number(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

// A fixed number of decimals: "0.850", "1.559".
inline std::string format_fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

}  // namespace deflash
