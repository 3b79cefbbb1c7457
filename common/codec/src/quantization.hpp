#pragma once
// The quantization grid handed to Draco, derived from an error bound.
//
// Draco 1.5.5 (AttributeQuantizationTransform with an explicit origin o and range R, b bits) computes, in float:
//   encode  q = int(floor(fl(fl(v - o) * fl(M / R)) + 0.5f))      M = float(2^b - 1)
//   decode  r = fl(fl(float(q) * fl(R / M)) + o)
// so the step is R / M and the rounding error is half a step, plus the float32 rounding of each operation. The
// explicit origin and range reach the encoder through draco::Options, which stores them as std::to_string text
// (six decimals) and reads them back with strtof/atof; the grid below only uses values that survive that trip
// exactly, so the parameters Draco uses are the ones the bound was computed for.
#include <array>
#include <string>

namespace deflash::codec::detail {

// The unit roundoff of float32 (round to nearest).
inline constexpr double kFloatRoundoff = 1.0 / (1 << 24);

// Draco's largest quantized value for `bits`, as the float it divides by (2^b for b > 24: float rounds it).
double draco_max_quantized(int bits);

// Worst-case |decoded - original| of one component quantized by Draco with this range and bits, for values in
// [origin, origin + range] and |origin| <= max_abs_origin: half a step, plus each float32 rounding of the two
// formulas above bounded by half an ulp of the largest magnitude that operand can reach. It grows with the range
// for fixed bits. See quantization.cpp for the term by term sum.
double component_error_bound(float range, int bits, double max_abs_origin);

// The largest float not above `value` that is a multiple of a power of two >= 2^-6 and has at most 24 significant
// bits: it prints exactly with std::to_string's six decimals and parses back to itself.
float snap_down_for_draco_options(double value);

// The smallest such float not below `value`, and at least 2^-6 (a range must be positive).
float snap_up_for_draco_options(double value);

// True when Draco's option round trip (std::to_string, then strtof / atof) returns exactly `value` in this process.
bool survives_draco_options(float value);

struct RangePlan {
  int bits = 0;
  float range = 0;             // >= the extent it was planned for
  double component_error = 0;  // component_error_bound(range, bits, max_abs_origin)
};

// Fewest bits, and the range for them with the largest step, such that every component of values spanning
// `extent` from an origin with |origin| <= max_abs_origin stays within `component_budget`. A larger step than
// extent / M compresses better, so the range is stretched up to what the budget allows rather than set to the
// extent. Throws Error naming `what` when no b <= 30 meets the budget.
// stated_bound is the bound as the caller gave it, for the message.
RangePlan plan_range(double extent, double max_abs_origin, double component_budget, double stated_bound,
                     const std::string& what);

struct QuantizationGrid {
  int bits = 0;
  std::array<float, 3> origin{};  // first `components` entries used
  float range = 0;
  double error_bound = 0;         // guaranteed: 3D distance for 3 components, absolute for 1
};

// The grid for values with per-component bounds [min[c], max[c]], c < components (1 or 3): the origin is the
// minimum snapped down to an option-safe float, and the error bound applies to the Euclidean distance over the
// components. Throws Error naming `what` when the bound cannot be met.
QuantizationGrid plan_quantization(const double* min, const double* max, int components, double max_error,
                                   const std::string& what);

}  // namespace deflash::codec::detail
