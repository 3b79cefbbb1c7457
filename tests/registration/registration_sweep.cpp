// Accuracy and speed sweep of the registration on the analytic plate: random full-range poses, full and
// top-only scans. Not a test (no ctest entry): run by hand, e.g.
//   registration_sweep [seeds=20] [scan_points=600000] [reference_points=200000]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <ctime>

#include "deflash/core/stopwatch.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/registration/registration.hpp"
#include "test_parts.hpp"

using namespace deflash;
using namespace deflash::registration;

namespace {
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}
using deflash::ms_since;
}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::size_t scan_points = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 600000;
  const std::size_t reference_points = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 200000;
  const int first_seed = argc > 4 ? std::atoi(argv[4]) : 1;
  const auto part = testing::Part::Plate;
  const auto surface = testing::sample_part(part, reference_points, 99);
  std::printf("threads %d, scan %zu points, reference %zu points\n", geometry::thread_count(), scan_points,
              reference_points);
  auto t = std::chrono::steady_clock::now();
  double c0 = cpu_ms();
  const RegistrationOptions options;
  PreparedReference reference = prepare_reference(surface.points, surface.normals, options);
  const double prepare_ms = ms_since(t);
  const double prepare_cpu_ms = cpu_ms() - c0;
  std::printf("prepare_reference %.1f ms: coarse %zu points (voxel %.3f mm), target %zu points (spacing %.3f mm)\n",
              prepare_ms, reference.coarse_points.size(), reference.sampling.coarse_voxel_mm,
              reference.target_tree->size(), reference.target_spacing_mm);
  double sum_cpu = 0;
  double worst_rot = 0, worst_trans = 0, sum_total = 0, max_total = 0;
  int failures = 0, runs = 0;
  for (int seed = first_seed; seed < first_seed + seeds; ++seed) {
    for (int top_only = 0; top_only < 2; ++top_only) {
      const geometry::Transform truth = testing::random_pose(std::uint64_t(seed));
      testing::ScanOptions so;
      so.points = scan_points;
      so.top_only = top_only != 0;
      so.seed = std::uint64_t(seed);
      const auto scan = testing::make_scan(part, truth, so);
      c0 = cpu_ms();
      const RegistrationResult r = register_to_scan(reference, scan, options);
      const double register_cpu_ms = cpu_ms() - c0;
      sum_cpu += register_cpu_ms;
      const double rot = geometry::rotation_difference_deg(r.T_reference_to_scan, truth);
      const double trans = geometry::translation_difference_mm(r.T_reference_to_scan, truth);
      const double coarse_rot = geometry::rotation_difference_deg(r.coarse.T_reference_to_scan, truth);
      const bool ok = r.accepted && rot < 0.01 && trans < 0.01;
      failures += ok ? 0 : 1;
      ++runs;
      if (r.accepted) {
        worst_rot = std::max(worst_rot, rot);
        worst_trans = std::max(worst_trans, trans);
      }
      sum_total += r.timings.total_ms;
      max_total = std::max(max_total, r.timings.total_ms);
      const auto& tm = r.timings;
      std::printf(
          "seed %3d %s %s rot %.5f deg trans %.5f mm | coarse rot %.2f fit %.2f corr %zu inl %zu it %zu valid %zu | "
          "fine fit %.4f rmse %.4f it %d conv %d | pts %zu/%zu | ms down %.1f nrm %.1f feat %.1f match %.1f ransac %.1f "
          "icp %.1f total %.1f (cpu %.1f) %s\n",
          seed, top_only ? "top " : "full", ok ? "ok  " : "FAIL", rot, trans, coarse_rot, r.coarse.fitness,
          r.coarse.correspondences, r.coarse.inlier_correspondences, r.coarse.iterations, r.coarse.valid_hypotheses,
          r.fine.fitness, r.fine.inlier_rmse_mm, r.fine.iterations, int(r.fine.converged), r.scan_coarse_points,
          r.scan_fine_points, tm.downsample_ms, tm.normals_ms, tm.features_ms, tm.matching_ms, tm.ransac_ms, tm.icp_ms,
          tm.total_ms, register_cpu_ms, r.rejection_reason.c_str());
      std::fflush(stdout);
    }
  }
  std::printf("%d/%d ok; worst accepted rotation %.5f deg, translation %.5f mm; register mean %.1f ms, max %.1f ms; "
              "prepare %.1f ms; cpu (all threads): register mean %.1f ms, prepare %.1f ms\n",
              runs - failures, runs, worst_rot, worst_trans, sum_total / runs, max_total, prepare_ms, sum_cpu / runs,
              prepare_cpu_ms);
  return failures == 0 ? 0 : 1;
}
