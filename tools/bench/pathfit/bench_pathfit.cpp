// Time of the path-fitting steps on the analytic test plate (tests/pathfit/plate.hpp): ~500k body points
// at 0.18 mm spacing. Prints one line per repetition (wall ms per step and the CPU time).
//
//   bench_pathfit [REPETITIONS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include "deflash/pathfit/contour.hpp"
#include "deflash/pathfit/lift.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/pathfit/validation.hpp"
#include "plate.hpp"

int main(int argc, char** argv) {
  using namespace deflash::pathfit;
  const int repetitions = argc > 1 ? std::atoi(argv[1]) : 3;
  const test::PlateOptions o = test::tilted_plate(0.18);
  const test::Plate plate = test::make_plate(o);
  const ProjectionFrame frame = test::frame_of(o);
  const ClosestOnBody closest = [&o](const Eigen::Vector3d& x) { return test::plate_closest(o, x); };
  using clock = std::chrono::steady_clock;
  for (int rep = 0; rep < repetitions; ++rep) {
    const std::clock_t c0 = std::clock();
    const auto t0 = clock::now();
    const Contour contour = trace_body_contour(plate.body, frame);
    const auto t1 = clock::now();
    const LiftedContour lifted = lift_contour(contour, frame, plate.flash, plate.heights, {}, &closest);
    const auto t2 = clock::now();
    const FitSplit split = split_fitting_verification(lifted);
    const Nurbs curve = interpolate_cubic(split.fitting_points, true);
    const auto t3 = clock::now();
    const Validation v = validate_path(curve, split.verification_points);
    const auto t4 = clock::now();
    const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    std::printf("%zu body, %zu flash points: contour %.1f ms, lift %.1f ms, split+fit %.2f ms, validation %.2f ms, "
                "total %.1f ms, CPU time %.1f ms (E_rms %.4f mm)\n",
                plate.body.size(), plate.flash.size(), ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t3, t4), ms(t0, t4),
                cpu_ms, v.e_rms_mm);
  }
  return 0;
}
