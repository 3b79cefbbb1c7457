#include "grid_runs.hpp"

#include <numeric>
#include <string>

#include "deflash/core/error.hpp"
#include "varint.hpp"

namespace deflash::codec::detail {

std::vector<std::uint8_t> encode_grid_runs(const std::vector<std::uint32_t>& cells) {
  std::vector<std::uint8_t> out;
  out.reserve(64);
  std::uint32_t next = 0;  // first cell after the previous run
  for (std::size_t i = 0; i < cells.size();) {
    std::size_t end = i + 1;
    while (end < cells.size() && cells[end] == cells[end - 1] + 1) ++end;
    append_varint(out, cells[i] - next);
    append_varint(out, static_cast<std::uint32_t>(end - i));
    next = cells[end - 1] + 1;
    i = end;
  }
  return out;
}

std::vector<std::uint32_t> decode_grid_runs(const std::uint8_t* data, std::size_t size, std::uint64_t cell_count,
                                            std::uint32_t point_count) {
  std::vector<std::uint32_t> cells;
  cells.reserve(point_count);
  std::uint64_t next = 0;
  std::size_t pos = 0;
  // Messages are only built on failure: there are thousands of runs.
  while (pos < size) {
    std::uint32_t skip = 0, take = 0;
    if (!read_varint(data, size, pos, skip) || !read_varint(data, size, pos, take))
      throw Error("payload: grid runs are truncated at byte " + std::to_string(pos));
    if (take == 0) throw Error("payload: grid run of zero cells at byte " + std::to_string(pos));
    next += skip;
    if (next + take > cell_count)
      throw Error("payload: grid runs go past the " + std::to_string(cell_count) + " cells");
    if (cells.size() + take > point_count)
      throw Error("payload: grid runs hold more cells than the " + std::to_string(point_count) + " points");
    cells.resize(cells.size() + take);
    std::iota(cells.end() - std::ptrdiff_t(take), cells.end(), static_cast<std::uint32_t>(next));
    next += take;
  }
  require(cells.size() == point_count, "payload: grid runs hold " + std::to_string(cells.size()) + " cells for " +
                                           std::to_string(point_count) + " points");
  return cells;
}

}  // namespace deflash::codec::detail
