#include "deflash/geometry/parallel.hpp"

#include <exception>

#include <omp.h>

namespace deflash::geometry {

void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body, std::size_t block_size) {
  if (n == 0) return;
  if (block_size == 0) block_size = 1;
  const std::size_t blocks = block_count(n, block_size);
  if (blocks == 1) {
    body(0, n);
    return;
  }
  std::vector<std::exception_ptr> errors(blocks);
  const auto block_total = static_cast<long long>(blocks);
#pragma omp parallel for schedule(dynamic, 1)
  for (long long b = 0; b < block_total; ++b) {
    const std::size_t begin = static_cast<std::size_t>(b) * block_size;
    const std::size_t end = begin + block_size < n ? begin + block_size : n;
    try {
      body(begin, end);
    } catch (...) {
      errors[static_cast<std::size_t>(b)] = std::current_exception();
    }
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

int thread_count() { return omp_get_max_threads(); }

}  // namespace deflash::geometry
