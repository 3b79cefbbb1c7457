#pragma once
// The scalar types PLY and PCD store, decoded from bytes of either byte order.
#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace deflash::io::detail {

enum class ScalarType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64 };

constexpr std::size_t byte_size(ScalarType type) {
  switch (type) {
    case ScalarType::Int8:
    case ScalarType::UInt8:
      return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16:
      return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32:
      return 4;
    case ScalarType::Int64:
    case ScalarType::UInt64:
    case ScalarType::Float64:
      return 8;
  }
  return 0;
}

constexpr bool is_integer(ScalarType type) { return type != ScalarType::Float32 && type != ScalarType::Float64; }

// Whether values of this type may become a float attribute: floating point (double rounds to the nearest
// float, as the caller asked for float attributes) and the integers a float holds exactly. Wider
// integers (labels, ids, packed colours) would silently change value, so they are skipped instead.
constexpr bool fits_float_attribute(ScalarType type) {
  switch (type) {
    case ScalarType::Int8:
    case ScalarType::UInt8:
    case ScalarType::Int16:
    case ScalarType::UInt16:
    case ScalarType::Float32:
    case ScalarType::Float64:
      return true;
    default:
      return false;
  }
}

// Converting a double beyond float's range to float is undefined behaviour; such a value means overflow.
inline float narrow_to_float(double value) {
  if (value > double(FLT_MAX)) return std::numeric_limits<float>::infinity();
  if (value < -double(FLT_MAX)) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(value);
}

// Byte-order loads written with shifts: portable, and the compiler turns them into one (swapping) load.
inline std::uint16_t load_u16(const unsigned char* p, bool big_endian) {
  return big_endian ? static_cast<std::uint16_t>(p[0] << 8 | p[1]) : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
}

inline std::uint32_t load_u32(const unsigned char* p, bool big_endian) {
  if (big_endian)
    return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
  return std::uint32_t(p[3]) << 24 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[1]) << 8 | std::uint32_t(p[0]);
}

inline std::uint64_t load_u64(const unsigned char* p, bool big_endian) {
  const std::uint64_t first = load_u32(p, big_endian), second = load_u32(p + 4, big_endian);
  return big_endian ? first << 32 | second : second << 32 | first;
}

inline double load_as_double(ScalarType type, const unsigned char* p, bool big_endian) {
  switch (type) {
    case ScalarType::Int8:
      return static_cast<std::int8_t>(p[0]);
    case ScalarType::UInt8:
      return p[0];
    case ScalarType::Int16:
      return static_cast<std::int16_t>(load_u16(p, big_endian));
    case ScalarType::UInt16:
      return load_u16(p, big_endian);
    case ScalarType::Int32:
      return static_cast<std::int32_t>(load_u32(p, big_endian));
    case ScalarType::UInt32:
      return load_u32(p, big_endian);
    case ScalarType::Int64:
      return static_cast<double>(static_cast<std::int64_t>(load_u64(p, big_endian)));
    case ScalarType::UInt64:
      return static_cast<double>(load_u64(p, big_endian));
    case ScalarType::Float32: {
      const std::uint32_t bits = load_u32(p, big_endian);
      float value;
      std::memcpy(&value, &bits, sizeof value);
      return value;
    }
    case ScalarType::Float64: {
      const std::uint64_t bits = load_u64(p, big_endian);
      double value;
      std::memcpy(&value, &bits, sizeof value);
      return value;
    }
  }
  return 0;
}

// For integer types only (list counts, vertex indices); UInt64 beyond int64 saturates, which every
// caller rejects as out of range anyway.
inline std::int64_t load_as_integer(ScalarType type, const unsigned char* p, bool big_endian) {
  switch (type) {
    case ScalarType::Int8:
      return static_cast<std::int8_t>(p[0]);
    case ScalarType::UInt8:
      return p[0];
    case ScalarType::Int16:
      return static_cast<std::int16_t>(load_u16(p, big_endian));
    case ScalarType::UInt16:
      return load_u16(p, big_endian);
    case ScalarType::Int32:
      return static_cast<std::int32_t>(load_u32(p, big_endian));
    case ScalarType::UInt32:
      return load_u32(p, big_endian);
    case ScalarType::Int64:
      return static_cast<std::int64_t>(load_u64(p, big_endian));
    case ScalarType::UInt64: {
      const std::uint64_t value = load_u64(p, big_endian);
      return value > std::uint64_t(std::numeric_limits<std::int64_t>::max()) ? std::numeric_limits<std::int64_t>::max()
                                                                             : static_cast<std::int64_t>(value);
    }
    case ScalarType::Float32:
    case ScalarType::Float64:
      break;
  }
  return 0;
}

// Decodes `count` values of one type spaced `stride` bytes apart, handing each to sink(index, value).
// The type is fixed per call, so the loop compiles without a per-value switch: the fast path for binary
// data of known size.
template <class Sink>
void decode_column(ScalarType type, bool big_endian, const unsigned char* first, std::size_t stride, std::size_t count,
                   Sink&& sink) {
  auto run = [&](auto type_constant) {
    constexpr ScalarType fixed_type = decltype(type_constant)::value;
    if (big_endian)
      for (std::size_t i = 0; i < count; ++i) sink(i, load_as_double(fixed_type, first + i * stride, true));
    else
      for (std::size_t i = 0; i < count; ++i) sink(i, load_as_double(fixed_type, first + i * stride, false));
  };
  using T = ScalarType;
  switch (type) {
    case T::Int8:
      run(std::integral_constant<T, T::Int8>{});
      break;
    case T::UInt8:
      run(std::integral_constant<T, T::UInt8>{});
      break;
    case T::Int16:
      run(std::integral_constant<T, T::Int16>{});
      break;
    case T::UInt16:
      run(std::integral_constant<T, T::UInt16>{});
      break;
    case T::Int32:
      run(std::integral_constant<T, T::Int32>{});
      break;
    case T::UInt32:
      run(std::integral_constant<T, T::UInt32>{});
      break;
    case T::Int64:
      run(std::integral_constant<T, T::Int64>{});
      break;
    case T::UInt64:
      run(std::integral_constant<T, T::UInt64>{});
      break;
    case T::Float32:
      run(std::integral_constant<T, T::Float32>{});
      break;
    case T::Float64:
      run(std::integral_constant<T, T::Float64>{});
      break;
  }
}

inline void store_u32(unsigned char* p, std::uint32_t value, bool big_endian) {
  for (int i = 0; i < 4; ++i) {
    const int shift = big_endian ? 24 - 8 * i : 8 * i;
    p[i] = static_cast<unsigned char>(value >> shift);
  }
}

inline void store_float(unsigned char* p, float value, bool big_endian) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  store_u32(p, bits, big_endian);
}

}  // namespace deflash::io::detail
