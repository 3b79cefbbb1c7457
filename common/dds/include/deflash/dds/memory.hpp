#pragma once
// Process-wide memory tuning for processes that publish or receive multi-megabyte samples.
#include <cstddef>

namespace deflash::dds {

// Makes glibc's malloc keep freed blocks of up to `mmap_threshold` bytes in the heap for reuse, and return
// free heap memory to the kernel only beyond `trim_threshold`.
//
// Why: Cyclone allocates a fresh buffer per large sample (serializing on write, reassembling and
// deserializing on receipt). With glibc's defaults each 2 MB buffer ended up freshly mapped from the kernel
// and page-faulted in (~440 faults per sample and end), which halved point-cloud throughput in
// tools/bench/transport. Call once, early in main(), in services that move point clouds. Cost: up to about
// `trim_threshold` of freed memory stays with the process. Returns false where the allocator does not take
// the settings (e.g. under AddressSanitizer); that only costs speed.
bool keep_large_buffers_for_reuse(std::size_t mmap_threshold = std::size_t{32} << 20,
                                  std::size_t trim_threshold = std::size_t{128} << 20);

}  // namespace deflash::dds
