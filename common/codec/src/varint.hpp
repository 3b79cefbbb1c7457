#pragma once
// LEB128 varints as Draco writes them (EncodeVarint<uint32_t>): 7 bits per byte, low bits first.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace deflash::codec::detail {

inline void append_varint(std::vector<std::uint8_t>& out, std::uint32_t value) {
  while (value >= 0x80) {
    out.push_back(static_cast<std::uint8_t>(value | 0x80));
    value >>= 7;
  }
  out.push_back(static_cast<std::uint8_t>(value));
}

// Reads one varint at data[pos], advancing pos; false when it runs past size or does not fit 32 bits.
inline bool read_varint(const std::uint8_t* data, std::size_t size, std::size_t& pos, std::uint32_t& value) {
  std::uint64_t result = 0;
  for (int shift = 0; shift < 35; shift += 7) {
    if (pos >= size) return false;
    const std::uint8_t byte = data[pos++];
    result |= std::uint64_t(byte & 0x7f) << shift;
    if (!(byte & 0x80)) {
      if (result > 0xffffffffu) return false;
      value = static_cast<std::uint32_t>(result);
      return true;
    }
  }
  return false;
}

}  // namespace deflash::codec::detail
