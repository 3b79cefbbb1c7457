#pragma once
// One generated casting, its flash job (pipeline run) and helpers shared by the simulator and verify tests.
// Built once per test executable: the casting and the run are the slow part.
#include <cmath>
#include <memory>

#include "deflash/geometry/geometry.hpp"
#include "deflash/pathfit/path_track.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/synthetic/casting.hpp"
#include "deflash/synthetic/grinding.hpp"

namespace deflash::testing {

struct GrindFixture {
  synthetic::Casting casting;
  std::unique_ptr<synthetic::CastingSurface> surface;  // exact, reference frame
  pipeline::PipelineOptions options;
  pipeline::ReferenceHandle reference;
  pipeline::Result job;
  pathfit::Nurbs path;  // the job's path, scan frame
  synthetic::GrindResult perfect;  // every pass run, the part refixtured (refixtured())
};

// The part taken off the fixture and put back: 0.4 deg about a tilted axis, 0.3 mm.
inline Eigen::Matrix4d refixtured() {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(0.2, -0.1, 0.15);
  return T;
}

inline const GrindFixture& grind_fixture() {
  static const GrindFixture* fixture = [] {
    auto* f = new GrindFixture;
    synthetic::CastingOptions o;
    o.seed = 31;
    o.shape = synthetic::CastingOptions::Shape::RoundedRectangle;
    o.scan_points = 80000;
    o.reference_points = 20000;
    f->casting = synthetic::generate_casting(o);
    f->surface = std::make_unique<synthetic::CastingSurface>(f->casting.shape);
    f->options.reference.mesh_sample_points = 30000;
    f->reference = pipeline::make_reference(f->casting.reference_mesh, f->options, "generated mesh");
    f->job = pipeline::run(*f->reference, f->casting.scan, f->options);
    if (f->job.path) {
      f->path = *f->job.path;
      synthetic::GrindOptions perfect;
      perfect.T_scan_to_post = refixtured();
      f->perfect = synthetic::grind(f->casting.scan, *f->surface, f->casting.T_reference_to_scan, f->path, perfect);
    }
    return f;
  }();
  return *fixture;
}

// Largest truth residual per span_mm span of the path (s from the simulator), over band points.
inline std::vector<double> truth_span_max(const synthetic::GrindResult& g, double span_mm, double length_mm) {
  std::vector<double> max(std::size_t(std::ceil(length_mm / span_mm)), 0.0);
  for (std::size_t i = 0; i < g.s_mm.size(); ++i) {
    if (g.s_mm[i] < 0) continue;
    const std::size_t j = std::min(max.size() - 1, std::size_t(g.s_mm[i] / span_mm));
    max[j] = std::max(max[j], double(g.residual_mm[i]));
  }
  return max;
}

}  // namespace deflash::testing
