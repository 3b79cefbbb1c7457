#include "deflash/dds/memory.hpp"

#include <malloc.h>

#include <climits>

namespace deflash::dds {

bool keep_large_buffers_for_reuse(std::size_t mmap_threshold, std::size_t trim_threshold) {
  // mallopt takes ints; glibc caps the mmap threshold at 32 MiB on 64-bit systems anyway.
  const auto as_int = [](std::size_t value) { return static_cast<int>(value > INT_MAX ? INT_MAX : value); };
  const bool mmap_set = mallopt(M_MMAP_THRESHOLD, as_int(mmap_threshold)) == 1;
  const bool trim_set = mallopt(M_TRIM_THRESHOLD, as_int(trim_threshold)) == 1;
  return mmap_set && trim_set;
}

}  // namespace deflash::dds
