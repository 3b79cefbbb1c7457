#pragma once
// Wall-clock milliseconds for timings in reports and logs.
#include <chrono>

namespace deflash {

// Milliseconds since `start` on the steady clock.
inline double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace deflash
