#pragma once
// Helpers shared by the registration sources; not part of the public API.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/registration/registration.hpp"

namespace deflash::registration {

// Throws Error naming an invalid single-level ICP option.
void validate_icp(const IcpOptions& options);

}  // namespace deflash::registration

namespace deflash::registration::detail {

// Principal spreads (standard deviations along the PCA axes, ascending, mm) of a point set: to reject
// degenerate clouds with a message that says what is wrong.
struct Spread {
  double smallest_mm = 0, middle_mm = 0, largest_mm = 0;
};
Spread principal_spread(const std::vector<Point3f>& points);

// Throws Error if the spread says the cloud is a point, a line or a plane. `what` names the cloud.
void require_three_dimensional(const Spread& spread, const std::string& what);

// Median distance from a point to its nearest other point, over an evenly strided subset.
double median_spacing(const geometry::KdTree& tree, std::size_t samples = 2000);

// Feature-space nearest neighbours of every scan feature and, if mutual is given, the mutual subset too,
// from one pass over the distance matrix (see registration::match_features).
void match_features(const std::vector<Feature>& reference, const std::vector<Feature>& scan,
                    std::vector<Correspondence>& nearest, std::vector<Correspondence>* mutual);

// registration::icp, optionally without the final evaluation pass (the last iteration's figures instead).
IcpResult icp(const std::vector<Point3f>& source, const geometry::KdTree& target_tree,
              const std::vector<Point3f>& target_normals, const Transform& T_source_to_target_initial,
              const IcpOptions& options, bool evaluate_final_pose);

std::string format_mm(double value_mm, int decimals = 3);  // "0.125 mm"

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  // wall-clock ms since construction or the previous lap
  double lap_ms() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - start_).count();
    start_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace deflash::registration::detail
