// The evidence gates against paths whose faults are known: one on the parting line passes; one that
// climbs the wall to the top edge, one that zigzags along the wall, and one that leaves the body fail,
// each with its own reason. E_max against points of the same wrong contour would pass them all.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/evidence.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "plate.hpp"

namespace deflash::pathfit {
namespace {

// A rounded-rectangle wall, vertical, parting plane z = 2 mm in a frame with the axis along +z.
struct Scene {
  test::RoundedRect outline;
  ProjectionFrame frame = make_projection_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  Contour contour;
  LiftedContour lifted;
  ClosestOnBody wall;  // the body's side wall (a prism), whatever the height

  Scene() {
    const int count = 800;
    for (int i = 0; i < count; ++i) {
      Eigen::Vector2d p, n;
      outline.at(outline.perimeter() * i / count, p, n);
      // The frame's (u, v) axes are not (x, y): store the contour in the frame's own coordinates.
      contour.points_uv.push_back(frame.project(Eigen::Vector3d(p.x(), p.y(), 0)));
    }
    contour.length_mm = outline.perimeter();
    lifted.parting_plane_scan.point = Eigen::Vector3d(0, 0, 2);
    lifted.parting_plane_scan.normal = Eigen::Vector3d::UnitZ();
    wall = [this](const Eigen::Vector3d& q) {
      Eigen::Vector2d p, n;
      outline.closest(q.head<2>(), p, n);
      geometry::SurfacePoint hit;
      hit.point = Eigen::Vector3d(p.x(), p.y(), q.z());
      hit.normal = Eigen::Vector3d(n.x(), n.y(), 0);
      return hit;
    };
  }

  // A closed cubic through the outline at height z(s) and pushed out by radial(s) (mm).
  template <typename Height, typename Radial>
  Nurbs path(Height z, Radial radial) const {
    std::vector<Eigen::Vector3d> points;
    const int count = 300;
    for (int i = 0; i < count; ++i) {
      const double s = outline.perimeter() * i / count;
      Eigen::Vector2d p, n;
      outline.at(s, p, n);
      const Eigen::Vector2d q = p + radial(s) * n;
      points.emplace_back(q.x(), q.y(), z(s));
    }
    return interpolate_cubic(points, true);
  }
};

TEST(Evidence, APathOnThePartingLinePasses) {
  const Scene scene;
  const Nurbs good = scene.path([](double) { return 2.0; }, [](double) { return 0.0; });
  const PathEvidence e = check_path_evidence(good, scene.contour, scene.lifted, scene.frame, &scene.wall);
  EXPECT_TRUE(e.passed) << e.failure;
  EXPECT_LT(e.parting_distance_max_mm, 1e-6);
  EXPECT_NEAR(e.length_excess, 0.0, 0.002);
  EXPECT_NEAR(e.outline_length_mm, scene.outline.perimeter(), 0.05);
  EXPECT_LT(e.off_body_max_mm, 0.01);
}

TEST(Evidence, APathThatClimbsTheWallToTheEdgeIsRefused) {
  const Scene scene;
  // Over a quarter of the outline the path runs up the wall to the top edge 9 mm above the fin, as it did
  // when PCA normals made false flash on the sharp edge.
  const double length = scene.outline.perimeter();
  const Nurbs climbing = scene.path(
      [&](double s) {
        const double x = s / length;
        return x > 0.3 && x < 0.55 ? 2.0 + 9.0 * std::pow(std::sin(M_PI * (x - 0.3) / 0.25), 2) : 2.0;
      },
      [](double) { return 0.0; });
  const PathEvidence e = check_path_evidence(climbing, scene.contour, scene.lifted, scene.frame, &scene.wall);
  EXPECT_FALSE(e.passed);
  EXPECT_NEAR(e.parting_distance_max_mm, 9.0, 0.05);
  EXPECT_NE(e.failure.find("parting plane"), std::string::npos) << e.failure;
  EXPECT_NE(e.failure.find("max_parting_distance_mm"), std::string::npos) << e.failure;
}

TEST(Evidence, APathThatZigzagsAlongTheWallIsRefusedByItsLength) {
  const Scene scene;
  // Within the axial limit everywhere (0.8 mm) but up and down every 6 mm: 10 % longer than the outline.
  const Nurbs zigzag = scene.path([](double s) { return 2.0 + 0.8 * std::sin(2 * M_PI * s / 6.0); },
                                  [](double) { return 0.0; });
  ValidationOptions options;
  const PathEvidence e = check_path_evidence(zigzag, scene.contour, scene.lifted, scene.frame, &scene.wall, options);
  EXPECT_FALSE(e.passed);
  EXPECT_LE(e.parting_distance_max_mm, options.max_parting_distance_mm);
  EXPECT_GT(e.length_excess, 0.05);
  EXPECT_NE(e.failure.find("max_length_excess"), std::string::npos) << e.failure;
}

TEST(Evidence, APathOffTheBodyIsRefused) {
  const Scene scene;
  const Nurbs outside = scene.path([](double) { return 2.0; },
                                   [&](double s) { return s > 100 && s < 130 ? 0.6 * std::sin(M_PI * (s - 100) / 30) : 0.0; });
  const PathEvidence e = check_path_evidence(outside, scene.contour, scene.lifted, scene.frame, &scene.wall);
  EXPECT_FALSE(e.passed);
  EXPECT_NEAR(e.off_body_max_mm, 0.6, 0.02);
  EXPECT_NE(e.failure.find("max_off_body_mm"), std::string::npos) << e.failure;
  // Without a body the same path passes the other checks.
  EXPECT_TRUE(check_path_evidence(outside, scene.contour, scene.lifted, scene.frame, nullptr).passed);
}

TEST(Evidence, RejectsBadOptions) {
  const Scene scene;
  const Nurbs good = scene.path([](double) { return 2.0; }, [](double) { return 0.0; });
  ValidationOptions options;
  options.max_length_excess = 0;
  EXPECT_THROW(check_path_evidence(good, scene.contour, scene.lifted, scene.frame, nullptr, options), Error);
}

}  // namespace
}  // namespace deflash::pathfit
