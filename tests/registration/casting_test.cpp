// Registration on the synthetic castings of deflash::synthetic (filleted, drafted, lobed outlines, a real
// parting-line fin): the pose must come back to a hundredth of a millimetre and a degree.
#include <gtest/gtest.h>

#include "deflash/geometry/geometry.hpp"
#include "deflash/registration/registration.hpp"
#include "deflash/synthetic/casting.hpp"

namespace deflash::registration {
namespace {

std::vector<Point3f> normals_of(const PointCloud& cloud) {
  const PointAttribute* nx = cloud.find_attribute("nx");
  const PointAttribute* ny = cloud.find_attribute("ny");
  const PointAttribute* nz = cloud.find_attribute("nz");
  std::vector<Point3f> normals(cloud.size());
  if (!nx || !ny || !nz) return normals;
  for (std::size_t i = 0; i < cloud.size(); ++i) normals[i] = {nx->values[i], ny->values[i], nz->values[i]};
  return normals;
}

TEST(RegisterCasting, RecoversTheTruePoseOfGeneratedCastings) {
  for (std::uint32_t seed : {1u, 2u}) {
    synthetic::CastingOptions options;
    options.seed = seed;
    options.scan_points = 60000;
    options.reference_points = 25000;
    options.visibility = seed == 2 ? synthetic::CastingOptions::Visibility::TopOnly
                                   : synthetic::CastingOptions::Visibility::Full;
    const synthetic::Casting casting = synthetic::generate_casting(options);
    const PreparedReference reference = prepare_reference(casting.reference.points, normals_of(casting.reference));
    const RegistrationResult r = register_to_scan(reference, casting.scan.points);
    ASSERT_TRUE(r.accepted) << "seed " << seed << ": " << r.rejection_reason;
    EXPECT_LT(geometry::rotation_difference_deg(r.T_reference_to_scan, casting.T_reference_to_scan), 0.01) << seed;
    EXPECT_LT(geometry::translation_difference_mm(r.T_reference_to_scan, casting.T_reference_to_scan), 0.01) << seed;
  }
}

}  // namespace
}  // namespace deflash::registration
