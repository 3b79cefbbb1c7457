// The bound derivation against Draco's own quantizer, value by value.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include <draco/core/quantization_utils.h>

#include "deflash/codec/draco_codec.hpp"
#include "deflash/core/error.hpp"
#include "quantization.hpp"

namespace deflash::codec {
namespace {

using detail::component_error_bound;
using detail::draco_max_quantized;
using detail::plan_range;
using detail::snap_down_for_draco_options;
using detail::survives_draco_options;

// What AttributeQuantizationTransform does to one component, through Draco's own Quantizer and Dequantizer.
float draco_round_trip(float v, float origin, float range, int bits) {
  const auto max_quantized = static_cast<std::int32_t>((1u << bits) - 1);
  draco::Quantizer quantizer;
  quantizer.Init(range, max_quantized);
  draco::Dequantizer dequantizer;
  EXPECT_TRUE(dequantizer.Init(range, max_quantized));
  const std::int32_t q = quantizer.QuantizeFloat(v - origin);
  return dequantizer.DequantizeFloat(q) + origin;
}

TEST(Quantization, BitsForTheDefaultRasterScan) {
  // 1000 x 0.25 mm profiles: 249.75 mm between the first and last point.
  EXPECT_EQ(quantization_bits_for(249.75, 0.005), 16);
  EXPECT_EQ(quantization_bits_for(0, 0.005), 2);  // the range cannot be below 1/64 mm
}

TEST(Quantization, BitsGrowWithExtentAndShrinkWithTheBound) {
  int previous = 0;
  for (double extent = 0.01; extent < 5000; extent *= 1.7) {
    const int bits = quantization_bits_for(extent, 0.005);
    EXPECT_GE(bits, previous) << extent;
    previous = bits;
  }
  previous = 31;
  for (double bound = 1e-4; bound < 10; bound *= 1.9) {
    const int bits = quantization_bits_for(100, bound);
    EXPECT_LE(bits, previous) << bound;
    previous = bits;
  }
  EXPECT_GE(quantization_bits_for(100, 0.005, 4000), quantization_bits_for(100, 0.005));
}

TEST(Quantization, UnreachableBoundsAreErrorsThatSayWhy) {
  try {
    quantization_bits_for(250, 1e-8);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("more than 30 quantization bits"), std::string::npos) << e.what();
  }
  try {
    quantization_bits_for(20000, 0.005);  // float32 arithmetic over 20 m rounds by more than 0.005 mm
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("float32"), std::string::npos) << e.what();
  }
  try {
    quantization_bits_for(1, 0.005, 1e7);  // at 10 km, float32 steps are 1 mm
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("float32"), std::string::npos) << e.what();
  }
  EXPECT_THROW(quantization_bits_for(-1, 0.005), Error);
  EXPECT_THROW(quantization_bits_for(1, 0), Error);
  EXPECT_THROW(quantization_bits_for(std::nan(""), 0.005), Error);
  EXPECT_NO_THROW(quantization_bits_for(5000, 0.005, 2000));
}

TEST(Quantization, SnappedValuesSurviveDracosTextOptions) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> exponent(-8, 9);
  for (int i = 0; i < 20000; ++i) {
    const double value = (rng() & 1 ? 1 : -1) * std::pow(10.0, exponent(rng));
    const float snapped = snap_down_for_draco_options(value);
    ASSERT_LE(double(snapped), value);
    ASSERT_TRUE(survives_draco_options(snapped)) << value;
    // Never more than one quantum (2^-6, or the float spacing above 2^17) below.
    ASSERT_LE(value - snapped, std::max(1.0 / 64, std::fabs(value) * std::ldexp(1.0, -22))) << value;
  }
  // Small values with more than six decimals do not survive: the reason for snapping at all.
  EXPECT_FALSE(survives_draco_options(0.1234567f));
  EXPECT_FALSE(survives_draco_options(-3.1415927e-3f));
  EXPECT_TRUE(survives_draco_options(0.1f));  // the nearest float to its six-decimal text
}

TEST(Quantization, PlannedRangeIsTheLargestForTheFewestBits) {
  for (double extent : {0.0, 0.1, 1.0, 37.0, 249.75, 1000.0, 5000.0}) {
    const double budget = 0.005 / std::sqrt(3.0);
    const detail::RangePlan plan = plan_range(extent, 0, budget, 0.005, "test");
    EXPECT_GE(double(plan.range), extent);
    EXPECT_LE(plan.component_error, budget);
    EXPECT_DOUBLE_EQ(plan.component_error, component_error_bound(plan.range, plan.bits, 0));
    // One bit fewer cannot span the extent within the budget, even with the narrowest range that covers it.
    if (plan.bits > 1) {
      EXPECT_GT(component_error_bound(detail::snap_up_for_draco_options(extent), plan.bits - 1, 0), budget) << extent;
    }
    // And a wider range (a coarser step) would break the budget.
    const float wider = snap_down_for_draco_options(double(plan.range) * 1.001 + 1.0 / 64);
    EXPECT_GT(component_error_bound(wider, plan.bits, 0), budget) << extent;
  }
}

// The analysis behind component_error_bound, against Draco's Quantizer/Dequantizer for every bit count, at
// ranges and origins from tiny to metres, including the values where rounding is worst (the ends of the range,
// half steps, values right next to them).
TEST(Quantization, DracoRoundTripStaysWithinTheComponentBound) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  double closest = 0;  // largest observed error / bound
  for (int bits = 1; bits <= 30; ++bits) {
    for (int trial = 0; trial < 60; ++trial) {
      const float range = std::max(1.0f / 64, snap_down_for_draco_options(std::pow(10.0, -1 + 5 * unit(rng))));
      const double origin_scale = trial % 3 == 0 ? 0 : std::pow(10.0, -2 + 6 * unit(rng));
      const float origin = snap_down_for_draco_options((unit(rng) - 0.5) * 2 * origin_scale);
      const double bound = component_error_bound(range, bits, std::fabs(origin));
      const double step = range / draco_max_quantized(bits);
      for (int k = 0; k < 400; ++k) {
        double target;
        switch (k % 4) {
          case 0: target = origin + unit(rng) * range; break;
          case 1: target = origin + (std::floor(unit(rng) * draco_max_quantized(bits)) + 0.5) * step; break;
          case 2: target = origin + range * (1 - unit(rng) * 1e-6); break;
          default: target = origin + unit(rng) * 1e-3 * range; break;
        }
        float v = static_cast<float>(target);
        if (k % 8 == 5) v = std::nextafter(v, 1e30f);
        v = std::min(std::max(v, origin), static_cast<float>(double(origin) + range));
        if (double(v) - origin > range) v = std::nextafter(v, -1e30f);
        const float r = draco_round_trip(v, origin, range, bits);
        const double error = std::fabs(double(r) - v);
        ASSERT_LE(error, bound) << "bits " << bits << " range " << range << " origin " << origin << " v " << v;
        closest = std::max(closest, error / bound);
      }
    }
  }
  RecordProperty("closest_to_bound", std::to_string(closest));
  EXPECT_GT(closest, 0.9);  // the bound is tight, not a wide margin
}

}  // namespace
}  // namespace deflash::codec
