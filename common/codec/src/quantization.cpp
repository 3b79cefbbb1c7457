#include "quantization.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"

namespace deflash::codec::detail {
namespace {

constexpr int kMaxBits = 30;  // AttributeQuantizationTransform::IsQuantizationValid

// The terms below are each exact bounds of one rounding; products of two of them (relative size ~u) are not
// written out, this factor covers them many times over.
constexpr double kSecondOrderSlack = 1 + 1e-5;

// Half an ulp of float32 at magnitudes up to z: the largest rounding error of an operation whose exact result
// lies in [-z, z] (round to nearest; 2^-150 covers the subnormals).
double half_ulp(double z) {
  if (!(z > 0)) return std::ldexp(1.0, -150);
  int exponent = 0;
  std::frexp(z, &exponent);  // z = m * 2^exponent, 0.5 <= m < 1
  return std::max(std::ldexp(1.0, exponent - 25), std::ldexp(1.0, -150));
}

}  // namespace

double draco_max_quantized(int bits) {
  const auto max_value = static_cast<std::int32_t>((std::uint32_t{1} << bits) - 1);
  return static_cast<double>(static_cast<float>(max_value));
}

double component_error_bound(float range, int bits, double max_abs_origin) {
  const double m = draco_max_quantized(bits);
  const double r = range;
  const double step = r / m;
  // fl(M / R) and fl(R / M), as Quantizer::Init and Dequantizer::Init compute them, are within a relative u of the
  // exact quotients. (Their actual rounding is smaller for most ranges, but using it would make the bound jump up
  // and down with the range, and plan_range relies on it growing with the range.)
  const double inverse_delta_max = m / r * (1 + kFloatRoundoff);
  const double delta_max = step * (1 + kFloatRoundoff);

  // Quantization, in units of steps. x = v - o in [0, R]; S = x M / R is what q should round.
  //   d = fl(x):            |d - x| <= half_ulp(R), times the inverse delta
  //   d * fl(M/R):          off by x * |fl(M/R) - M/R| <= u M
  //   s = fl(d * fl(M/R)):  half_ulp of its largest value
  //   fl(s + 0.5):          half_ulp of that plus a half
  //   q = floor(.):         within 1/2 of s + (the error of the addition)
  const double subtraction = half_ulp(r) * inverse_delta_max;
  const double inverse_rounding = m * kFloatRoundoff;
  const double s_max = (r + half_ulp(r)) * inverse_delta_max;
  const double product = half_ulp(s_max);
  const double addition = half_ulp(s_max + product + 0.5);
  const double q_error = 0.5 + addition + product + subtraction + inverse_rounding;

  // Dequantization, in mm. q <= q_max.
  //   float(q):             exact up to 2^24
  //   float(q) * fl(R/M):   off from q * step by float(q)'s error times delta, plus q * |fl(R/M) - R/M| <= q u step
  //   t = fl(.):            half_ulp of its largest value
  //   fl(t + o):            half_ulp of |t + o| <= |o| + t
  const double q_max = std::floor(s_max + product + 0.5 + addition);
  const double conversion = q_max > std::ldexp(1.0, 24) ? half_ulp(q_max) * delta_max : 0;
  const double delta_rounding = q_max * step * kFloatRoundoff;
  const double t_max = (q_max + half_ulp(q_max)) * delta_max;
  const double t_rounding = half_ulp(t_max);
  const double origin_addition = half_ulp(max_abs_origin + t_max + t_rounding);

  const double rounding = (q_error - 0.5) * step + conversion + delta_rounding + t_rounding + origin_addition;
  return step / 2 + rounding * kSecondOrderSlack;
}

namespace {

// Multiples of 2^-6 have at most six decimals, so %f prints them exactly; keeping value / quantum below 2^23 keeps
// the multiple a float. Above 2^17 the quantum grows with the value and the text is an exact integer.
double option_quantum(double magnitude) {
  int exponent = -6;
  while (std::ldexp(1.0, exponent + 23) <= magnitude) ++exponent;
  return std::ldexp(1.0, exponent);
}

}  // namespace

float snap_up_for_draco_options(double value) {
  const double quantum = option_quantum(std::fabs(value));
  return static_cast<float>(std::max(1.0, std::ceil(value / quantum)) * quantum);
}

float snap_down_for_draco_options(double value) {
  const double quantum = option_quantum(std::fabs(value));
  return static_cast<float>(std::floor(value / quantum) * quantum);
}

bool survives_draco_options(float value) {
  // Options::SetVector / SetFloat store std::to_string(value); GetVector parses with strtof, GetFloat with atof.
  const std::string text = std::to_string(value);
  return std::strtof(text.c_str(), nullptr) == value && static_cast<float>(std::atof(text.c_str())) == value;
}

RangePlan plan_range(double extent, double max_abs_origin, double component_budget, double stated_bound,
                     const std::string& what) {
  const float narrowest = snap_up_for_draco_options(extent);
  // Half a step is the error of a perfect quantizer: if that alone needs more than 30 bits, say so first.
  if (double(narrowest) / (2 * draco_max_quantized(kMaxBits)) > component_budget)
    throw Error(what + ": a maximum error of " + format_number(stated_bound) + " over an extent of " + format_number(extent) +
                " needs more than " + std::to_string(kMaxBits) + " quantization bits (Draco's limit)");
  // Even a perfect quantizer has to store the result as a float32 at these coordinates.
  if (half_ulp(max_abs_origin + extent) >= component_budget)
    throw Error(what + ": a maximum error of " + format_number(stated_bound) + " cannot be guaranteed at coordinates up to " +
                format_number(max_abs_origin + extent) + ": float32 resolution alone is coarser there");
  // The fewest bits are those for which the smallest range spanning the extent already meets the budget.
  for (int bits = 1; bits <= kMaxBits; ++bits) {
    const double m = draco_max_quantized(bits);
    if (component_error_bound(narrowest, bits, max_abs_origin) > component_budget) continue;
    // Then the widest range, i.e. the largest step, that still does: it compresses best. The error is at least half
    // a step, which caps the range; in between it grows with the range, so bisect.
    float fits = narrowest;
    double over = component_budget * 2 * m;  // too wide (or not option-safe)
    for (int round = 0; round < 80; ++round) {
      float range = snap_down_for_draco_options((double(fits) + over) / 2);
      const bool last = range <= fits;
      // Less than two quanta apart: the only candidate left is the widest option-safe range below `over`.
      if (last) range = snap_down_for_draco_options(std::nextafter(over, 0.0));
      if (range > fits && component_error_bound(range, bits, max_abs_origin) <= component_budget)
        fits = range;
      else
        over = range;
      if (last) break;
    }
    return {bits, fits, component_error_bound(fits, bits, max_abs_origin)};
  }
  throw Error(what + ": a maximum error of " + format_number(stated_bound) + " cannot be guaranteed over an extent of " +
              format_number(extent) + " at coordinates up to " + format_number(max_abs_origin + extent) +
              ": Draco's float32 quantization arithmetic rounds by more than that at any bit count");
}

QuantizationGrid plan_quantization(const double* min, const double* max, int components, double max_error,
                                   const std::string& what) {
  QuantizationGrid grid;
  double extent = 0;
  double max_abs_origin = 0;
  for (int c = 0; c < components; ++c) {
    grid.origin[c] = snap_down_for_draco_options(min[c]);
    if (!survives_draco_options(grid.origin[c]))
      throw Error(what + ": the quantization origin " + format_number(grid.origin[c]) +
                  " does not survive Draco's text options in the current C locale");
    // The 1e-12 keeps the rounding of this double difference from putting the maximum past the range.
    extent = std::max(extent, (max[c] - double(grid.origin[c])) * (1 + 1e-12));
    max_abs_origin = std::max(max_abs_origin, std::fabs(double(grid.origin[c])));
  }
  // Per-component errors e combine to sqrt(components) * e at most; the factor below one keeps the product from
  // rounding past max_error.
  const double spread = std::sqrt(double(components));
  const RangePlan plan = plan_range(extent, max_abs_origin, max_error / spread * (1 - 1e-12), max_error, what);
  if (!survives_draco_options(plan.range))
    throw Error(what + ": the quantization range " + format_number(plan.range) +
                " does not survive Draco's text options in the current C locale");
  grid.bits = plan.bits;
  grid.range = plan.range;
  grid.error_bound = plan.component_error * spread;
  return grid;
}

}  // namespace deflash::codec::detail
