#pragma once
// The grid cells of an organized cloud as runs, for sequential coding.
//
// Sequential coding keeps the point order, so the cells only need to say which cells hold a point: alternating
// LEB128 varints (missing cells before a run, cells in the run >= 1). A raster scan has a few runs per profile
// (dropouts, holes), so this costs ~15 KB for 600k points and a millisecond, where a Draco integer attribute costs
// about half the bytes but some 30 ms of encode + decode time.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace deflash::codec::detail {

std::vector<std::uint8_t> encode_grid_runs(const std::vector<std::uint32_t>& cells);

// Throws Error unless the runs describe exactly point_count strictly increasing cells below cell_count.
std::vector<std::uint32_t> decode_grid_runs(const std::uint8_t* data, std::size_t size, std::uint64_t cell_count,
                                            std::uint32_t point_count);

}  // namespace deflash::codec::detail
