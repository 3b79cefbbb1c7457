#pragma once
// Shared helpers for the point-cloud I/O tests: hand-built file bytes and error checks.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

#include "deflash/core/error.hpp"
#include "deflash/core/point_cloud.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "scratch_dir.hpp"

namespace deflash::io::test {

using deflash::testing::ScratchDir;

inline void write_bytes(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

inline std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// File contents spelled out byte by byte, in the byte order the test asks for.
class Bytes {
 public:
  Bytes& text(std::string_view text) {
    data_ += text;
    return *this;
  }
  template <typename T>
  Bytes& little(T value) {
    return put(value, false);
  }
  template <typename T>
  Bytes& big(T value) {
    return put(value, true);
  }
  template <typename T>
  Bytes& put(T value, bool big_endian) {
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    // The test machine is little-endian (x86-64/arm64 Debian); big-endian bytes are its reverse.
    for (std::size_t i = 0; i < sizeof(T); ++i) data_ += static_cast<char>(raw[big_endian ? sizeof(T) - 1 - i : i]);
    return *this;
  }
  const std::string& str() const { return data_; }

 private:
  std::string data_;
};

// The message of the deflash::Error the call throws; a test failure if it throws nothing or another type.
inline std::string error_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-deflash exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no Error thrown";
  return {};
}

inline void expect_fragments(const std::string& message, const std::vector<std::string>& fragments) {
  for (const std::string& fragment : fragments)
    EXPECT_NE(message.find(fragment), std::string::npos) << "message lacks \"" << fragment << "\": " << message;
}

// The call throws deflash::Error and its message contains every fragment.
#define EXPECT_ERROR(call, ...)                                                                                 \
  do {                                                                                                          \
    SCOPED_TRACE(#call);                                                                                        \
    ::deflash::io::test::expect_fragments(::deflash::io::test::error_of([&] { (void)(call); }), {__VA_ARGS__}); \
  } while (false)

// A small unordered cloud with a unit-carrying attribute and one without a unit, including values that
// need every bit of a float to survive a text round trip.
inline PointCloud sample_cloud() {
  PointCloud cloud;
  cloud.points = {{0.0f, 0.0f, 0.0f}, {1.5f, -2.25f, 3.125f}, {0.1f, 1e-7f, -123456.789f}, {3.4e38f, -1e-38f, 7.0f}};
  cloud.attributes.push_back({"height", "mm", {0.25f, -1.0f, 1.0f / 3.0f, 2.0f}});
  cloud.attributes.push_back({"intensity", "", {0.0f, 0.5f, 1.0f, 0.7f}});
  return cloud;
}

// The points, attributes (names, units, values bit for bit) and grid of two clouds match.
inline void expect_same_cloud(const PointCloud& expected, const PointCloud& actual) {
  ASSERT_EQ(expected.points.size(), actual.points.size());
  for (std::size_t i = 0; i < expected.points.size(); ++i)
    EXPECT_EQ(expected.points[i], actual.points[i]) << "point " << i;
  ASSERT_EQ(expected.attributes.size(), actual.attributes.size());
  for (std::size_t a = 0; a < expected.attributes.size(); ++a) {
    const PointAttribute& e = expected.attributes[a];
    const PointAttribute& r = actual.attributes[a];
    EXPECT_EQ(e.name, r.name);
    EXPECT_EQ(e.unit, r.unit) << e.name;
    ASSERT_EQ(e.values.size(), r.values.size()) << e.name;
    for (std::size_t i = 0; i < e.values.size(); ++i)
      EXPECT_EQ(std::memcmp(&e.values[i], &r.values[i], sizeof(float)), 0)
          << e.name << "[" << i << "] " << e.values[i] << " vs " << r.values[i];
  }
  EXPECT_EQ(expected.grid.width, actual.grid.width);
  EXPECT_EQ(expected.grid.height, actual.grid.height);
  EXPECT_EQ(expected.grid.cell, actual.grid.cell);
}

}  // namespace deflash::io::test
