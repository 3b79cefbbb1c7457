// Writing a casting and reading its ground truth back, as the benchmarks do.
#include <gtest/gtest.h>

#include <fstream>

#include "casting_test_support.hpp"
#include "deflash/core/error.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "deflash/synthetic/casting.hpp"
#include "scratch_dir.hpp"

namespace deflash::synthetic {
namespace {

using deflash::testing::ScratchDir;

TEST(CastingFiles, RoundTripKeepsEverything) {
  ScratchDir dir;
  const Casting c = generate_casting(test::small_options(3, 20000, 5000));
  write_casting(c, dir.path());
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"reference.ply", "reference_points.ply", "reference_xyz.ply",
                                                     "scan.pcd", "truth.json", "truth.ply"}));
  const Casting r = read_casting(dir.path());
  EXPECT_EQ(r.T_reference_to_scan, c.T_reference_to_scan);
  EXPECT_EQ(r.z_parting_mm, c.z_parting_mm);
  EXPECT_EQ(r.axis_scan, c.axis_scan);
  EXPECT_EQ(r.scan.points, c.scan.points);
  EXPECT_EQ(r.is_flash, c.is_flash);
  EXPECT_EQ(r.is_outlier, c.is_outlier);
  EXPECT_EQ(r.true_height_mm, c.true_height_mm);
  EXPECT_EQ(r.true_contour_scan, c.true_contour_scan);
  EXPECT_EQ(r.true_contour_protrusion_mm, c.true_contour_protrusion_mm);
  EXPECT_EQ(r.reference_mesh.vertices, c.reference_mesh.vertices);
  EXPECT_EQ(r.reference_mesh.triangles, c.reference_mesh.triangles);
  EXPECT_EQ(r.reference.points, c.reference.points);
  ASSERT_NE(r.reference.find_attribute("nz"), nullptr);
  EXPECT_EQ(r.reference.find_attribute("nz")->values, c.reference.find_attribute("nz")->values);
  EXPECT_EQ(r.options.seed, c.options.seed);
  EXPECT_EQ(r.options.scan_points, c.options.scan_points);
  // The shape comes back exactly: the same analytic surface, the same mesh.
  ASSERT_EQ(r.shape.outline.size(), c.shape.outline.size());
  EXPECT_EQ(casting_mesh(r.shape).vertices, c.reference_mesh.vertices);
  const CastingSurface original(c.shape), restored(r.shape);
  for (std::size_t i = 0; i < c.reference.size(); i += 97) {
    const Eigen::Vector3d q = geometry::to_eigen(c.reference.points[i]) + Eigen::Vector3d(0.3, -0.2, 0.1);
    EXPECT_EQ(original.signed_distance_mm(q), restored.signed_distance_mm(q));
  }
  // The plain reference is what users often have: the same points, no normals.
  const io::ReadResult xyz = io::read_ply(dir.file("reference_xyz.ply"));
  EXPECT_EQ(xyz.cloud.points, c.reference.points);
  EXPECT_TRUE(xyz.cloud.attributes.empty());
  // The scan file is what a scanner would deliver: the points, nothing else.
  const io::ReadResult scan = io::read_pcd(dir.file("scan.pcd"));
  EXPECT_EQ(scan.cloud.points, c.scan.points);
  EXPECT_TRUE(scan.cloud.attributes.empty());
}

TEST(CastingFiles, ReadingNamesTheBrokenFile) {
  ScratchDir dir;
  write_casting(generate_casting(test::small_options(4, 100, 100)), dir.path());
  {
    std::ofstream(dir.file("truth.json")) << "{\"schema\": \"something/else\"}";
  }
  try {
    read_casting_truth(dir.path());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truth.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("schema"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_casting_truth(dir.file("missing")), Error);
}

}  // namespace
}  // namespace deflash::synthetic
