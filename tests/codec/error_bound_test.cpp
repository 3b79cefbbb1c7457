// Proof of the error bound on whole clouds: every decoded point (and attribute value) against its original, for
// clouds from one point to a million, extents from 0.1 mm to 5 m, near and far from the origin, flat and linear
// clouds with zero-extent axes, both codings.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <sstream>
#include <string>

#include "cloud_checks.hpp"
#include "deflash/codec/draco_codec.hpp"
#include "deflash/core/error.hpp"
#include "deflash/synthetic/raster_scan.hpp"

namespace deflash::codec {
namespace {

enum class Shape { Cube, Flat, Line, Duplicates };

const char* name(Shape shape) {
  switch (shape) {
    case Shape::Cube: return "cube";
    case Shape::Flat: return "flat";
    case Shape::Line: return "line";
    case Shape::Duplicates: return "duplicates";
  }
  return "?";
}

// Uniform points in a box of side `extent` at `offset`; flat: z constant; line: y and z constant; duplicates:
// every point appears twice, with different attribute values.
PointCloud cloud_of(Shape shape, std::size_t n, double extent, const Point3f& offset, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  PointCloud cloud;
  cloud.frame_id = "test";
  PointAttribute height{"height", "mm", {}}, intensity{"intensity", "", {}};
  for (std::size_t i = 0; i < n; ++i) {
    Point3f p{static_cast<float>(offset.x + unit(rng) * extent), static_cast<float>(offset.y + unit(rng) * extent),
              static_cast<float>(offset.z + unit(rng) * extent)};
    if (shape == Shape::Flat || shape == Shape::Line) p.z = offset.z;
    if (shape == Shape::Line) p.y = offset.y;
    if (shape == Shape::Duplicates && i % 2 == 1) p = cloud.points.back();
    cloud.points.push_back(p);
    // Heights of a part: at most 100 mm at any cloud size (its own bound is 0.005 too).
    height.values.push_back(static_cast<float>(unit(rng) * std::min(extent, 100.0)));
    intensity.values.push_back(static_cast<float>(unit(rng)));
  }
  cloud.attributes = {std::move(height), std::move(intensity)};
  return cloud;
}

struct Case {
  Shape shape;
  std::size_t n;
  double extent;
  Point3f offset;
  double max_error = kDefaultMaxErrorMm;
};

std::string describe(const Case& c, Encoding encoding) {
  std::ostringstream out;
  out << name(c.shape) << " n=" << c.n << " extent=" << c.extent << " offset=(" << c.offset.x << "," << c.offset.y
      << "," << c.offset.z << ") bound=" << c.max_error
      << (encoding == Encoding::Sequential ? " sequential" : " kd-tree");
  return out.str();
}

void check_case(const Case& c, Encoding encoding, std::uint64_t seed) {
  SCOPED_TRACE(describe(c, encoding));
  const PointCloud cloud = cloud_of(c.shape, c.n, c.extent, c.offset, seed);
  EncodeOptions options;
  options.max_error_mm = c.max_error;
  options.encoding = encoding;
  options.attribute_max_error["intensity"] = 1e-3;
  const EncodedCloud encoded = encode(cloud, options);
  const CloudHeader& h = encoded.header;
  ASSERT_LE(h.max_error_mm, c.max_error);
  ASSERT_LE(h.attributes[0].max_error, kDefaultMaxErrorMm);
  ASSERT_LE(h.attributes[1].max_error, 1e-3);
  const PointCloud decoded = decode(encoded);
  testing::Deviation deviation;
  if (encoding == Encoding::Sequential)
    ASSERT_TRUE(testing::ordered_within_bound(cloud, decoded, h, &deviation));
  else
    ASSERT_TRUE(testing::matched_within_bound(cloud, decoded, h, &deviation));
  EXPECT_LE(deviation.max_position_mm, h.max_error_mm);
}

TEST(ErrorBound, HoldsForEveryPointAcrossSizesExtentsAndOffsets) {
  const Point3f near{0, 0, 0}, far{2000, -350, 120}, negative{-1500, -2000, -800};
  std::uint64_t seed = 1;
  for (Shape shape : {Shape::Cube, Shape::Flat, Shape::Line, Shape::Duplicates})
    for (double extent : {0.1, 1.0, 37.0, 250.0, 1000.0, 5000.0})
      for (const Point3f& offset : {near, far, negative})
        for (std::size_t n : {std::size_t{2}, std::size_t{7}, std::size_t{300}, std::size_t{5000}}) {
          // Keep tiny extents sparse enough for the matching to stay cheap (lines pack points tightest).
          if (n == 5000 && extent < 10 && shape != Shape::Cube) continue;
          for (Encoding encoding : {Encoding::Sequential, Encoding::KdTree})
            check_case({shape, n, extent, offset}, encoding, seed++);
        }
}

TEST(ErrorBound, HoldsForOtherBounds) {
  // Fine bounds only where float32 can resolve them at all: its half-ulp is 6e-5 mm at 2000 mm.
  struct Bound {
    double bound, extent;
    Point3f offset;
  };
  const Bound cases[] = {{1e-4, 0.1, {0, 0, 0}},      {1e-4, 30, {10, 5, 0}},       {1e-3, 0.1, {2000, 0, 0}},
                         {1e-3, 250, {2000, 0, 0}},   {1e-3, 900, {0, 0, 0}},       {0.05, 0.1, {2000, 0, 0}},
                         {0.05, 3000, {2000, 0, 0}},  {1.0, 250, {-1000, 0, 0}},    {20.0, 3000, {2000, 0, 0}},
                         {0.02, 20000, {0, 0, 0}}};
  std::uint64_t seed = 1000;
  for (const Bound& c : cases)
    for (Encoding encoding : {Encoding::Sequential, Encoding::KdTree})
      check_case({Shape::Cube, 3000, c.extent, c.offset, c.bound}, encoding, seed++);
}

TEST(ErrorBound, HoldsForASinglePoint) {
  for (const Point3f& p : {Point3f{0, 0, 0}, Point3f{2000.3f, -17.123457f, 1e-7f}, Point3f{1.0f / 64, 0.5f, 3}})
    for (Encoding encoding : {Encoding::Sequential, Encoding::KdTree}) {
      PointCloud cloud;
      cloud.points = {p};
      cloud.attributes = {{"height", "mm", {42.5f}}};
      EncodeOptions options;
      options.encoding = encoding;
      const EncodedCloud encoded = encode(cloud, options);
      const PointCloud decoded = decode(encoded);
      ASSERT_TRUE(testing::ordered_within_bound(cloud, decoded, encoded.header));
    }
}

TEST(ErrorBound, HoldsForAMillionPoints) {
  const PointCloud cloud = cloud_of(Shape::Cube, 1000000, 5000, {2000, 0, 0}, 77);
  for (Encoding encoding : {Encoding::Sequential, Encoding::KdTree}) {
    SCOPED_TRACE(encoding == Encoding::Sequential ? "sequential" : "kd-tree");
    EncodeOptions options;
    options.encoding = encoding;
    const EncodedCloud encoded = encode(cloud, options);
    const PointCloud decoded = decode(encoded);
    if (encoding == Encoding::Sequential)
      ASSERT_TRUE(testing::ordered_within_bound(cloud, decoded, encoded.header));
    else
      ASSERT_TRUE(testing::matched_within_bound(cloud, decoded, encoded.header));
  }
}

TEST(ErrorBound, HoldsForTheRasterScanInBothCodings) {
  synthetic::RasterScanOptions options;
  options.add_intensity = true;
  const PointCloud scan = synthetic::raster_scan(options);
  const EncodedCloud sequential = encode(scan);
  ASSERT_TRUE(testing::ordered_within_bound(scan, decode(sequential), sequential.header));
  const PointCloud shuffled = synthetic::shuffled_unordered(scan, 4);
  const EncodedCloud kd_tree = encode(shuffled);
  ASSERT_TRUE(testing::matched_within_bound(shuffled, decode(kd_tree), kd_tree.header));
}

TEST(ErrorBound, EncodeRefusesBoundsItCannotGuarantee) {
  // Draco's float32 arithmetic limits 0.005 mm to extents below about 8.7 m.
  PointCloud cloud = cloud_of(Shape::Cube, 100, 9000, {0, 0, 0}, 5);
  try {
    encode(cloud);
    FAIL() << "a 9 m cloud at 0.005 mm was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("float32"), std::string::npos) << e.what();
  }
  cloud = cloud_of(Shape::Cube, 100, 1, {0, 0, 0}, 5);
  EncodeOptions options;
  options.attribute_max_error["intensity"] = 1e-12;
  try {
    encode(cloud, options);
    FAIL() << "an attribute bound of 1e-12 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("attribute 'intensity'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace deflash::codec
