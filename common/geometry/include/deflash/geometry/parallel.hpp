#pragma once
// Data-parallel loops whose results do not depend on the number of threads.
//
// The range [0, n) is cut into blocks whose boundaries depend only on n and the block size, never on
// the thread count; a reduction sums its per-block partial results in block order. So the same input
// gives bit-identical output on a 2-core cell server and a 64-core one (services compare results).
#include <cstddef>
#include <functional>
#include <vector>

namespace deflash::geometry {

constexpr std::size_t kDefaultBlockSize = 4096;

// Calls body(begin, end) for consecutive blocks covering [0, n), blocks in parallel (OpenMP).
// Exceptions thrown by body are rethrown (the first one, by block order) after all blocks finished.
void parallel_for(std::size_t n, const std::function<void(std::size_t begin, std::size_t end)>& body,
                  std::size_t block_size = kDefaultBlockSize);

// Number of blocks parallel_for uses for n items.
inline std::size_t block_count(std::size_t n, std::size_t block_size = kDefaultBlockSize) {
  return (n + block_size - 1) / block_size;
}

// Deterministic reduction: partial = body(begin, end) per block, then combined in block order with
// `combine(accumulated, partial)` starting from `identity`.
template <typename T>
T parallel_reduce(std::size_t n, const T& identity, const std::function<T(std::size_t, std::size_t)>& body,
                  const std::function<void(T&, const T&)>& combine, std::size_t block_size = kDefaultBlockSize) {
  std::vector<T> partial(block_count(n, block_size), identity);
  parallel_for(
      n, [&](std::size_t begin, std::size_t end) { partial[begin / block_size] = body(begin, end); }, block_size);
  T total = identity;
  for (const T& p : partial) combine(total, p);
  return total;
}

// Threads parallel_for uses (OpenMP's, OMP_NUM_THREADS honoured).
int thread_count();

}  // namespace deflash::geometry
