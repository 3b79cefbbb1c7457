#include "deflash/io/point_cloud_io.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "deflash/synthetic/raster_scan.hpp"
#include "io_test_support.hpp"

namespace deflash::io {
namespace {

using test::ScratchDir;

TEST(PointCloudFile, ReaderIsChosenByExtensionInAnyCase) {
  ScratchDir dir;
  const PointCloud cloud = test::sample_cloud();
  write_ply(cloud, dir.file("a.PLY"));
  write_pcd(cloud, dir.file("b.Pcd"));
  test::expect_same_cloud(cloud, read_point_cloud(dir.file("a.PLY")).cloud);
  test::expect_same_cloud(cloud, read_point_cloud(dir.file("b.Pcd")).cloud);

  write_point_cloud(cloud, dir.file("c.ply"));
  write_point_cloud(cloud, dir.file("d.pcd"));
  EXPECT_EQ(test::read_bytes(dir.file("c.ply")).rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(test::read_bytes(dir.file("d.pcd")).find("\nDATA binary\n"), std::string::npos);
  test::expect_same_cloud(cloud, read_point_cloud(dir.file("c.ply")).cloud);
  test::expect_same_cloud(cloud, read_point_cloud(dir.file("d.pcd")).cloud);
}

TEST(PointCloudFile, UnknownExtensionIsNamed) {
  ScratchDir dir;
  test::write_bytes(dir.file("scan.xyz"), "1 2 3\n");
  EXPECT_ERROR(read_point_cloud(dir.file("scan.xyz")),
               "scan.xyz: unknown point cloud file extension '.xyz' (expected .ply or .pcd)");
  EXPECT_ERROR(read_point_cloud(dir.file("scan")), "scan: no file extension to choose a point cloud format by");
  EXPECT_ERROR(write_point_cloud(test::sample_cloud(), dir.file("out.las")),
               "out.las: unknown point cloud file extension '.las'");
}

TEST(PointCloudFile, WriteReplacesAnExistingFileWhole) {
  ScratchDir dir;
  const auto file = dir.file("scan.pcd");
  test::write_bytes(file, std::string(100000, 'x'));
  ASSERT_EQ(::chmod(file.c_str(), 0640), 0);
  write_pcd(test::sample_cloud(), file);
  test::expect_same_cloud(test::sample_cloud(), read_pcd(file).cloud);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"scan.pcd"});
}

TEST(PointCloudFile, FailedWriteLeavesThePreviousFileAndNoTemporary) {
  ScratchDir dir;
  const auto file = dir.file("scan.ply");
  write_ply(test::sample_cloud(), file);
  const std::string before = test::read_bytes(file);

  PointCloud broken = test::sample_cloud();
  broken.attributes[0].values.pop_back();
  EXPECT_ERROR(write_ply(broken, file), "scan.ply: attribute 'height' has 3 values for 4 points");
  EXPECT_EQ(test::read_bytes(file), before);

  // The target is a directory: the rename fails after the data was written.
  std::filesystem::create_directory(dir.file("taken.ply"));
  std::filesystem::create_directory(dir.file("taken.ply") / "inside");
  EXPECT_ERROR(write_ply(test::sample_cloud(), dir.file("taken.ply")),
               "taken.ply: cannot rename the temporary file over it");
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"scan.ply", "taken.ply"}));
}

TEST(PointCloudFile, WriteIntoAMissingDirectoryNamesThePath) {
  ScratchDir dir;
  EXPECT_ERROR(write_pcd(test::sample_cloud(), dir.file("no/such/dir/x.pcd")),
               "no/such/dir/x.pcd: cannot create temporary file", "No such file or directory");
}

// Every prefix of a valid file, and seeded random byte corruptions of it, either read or fail with
// deflash::Error: never a crash, a hang or a read out of bounds (the sanitizer build checks the last).
void expect_only_clean_failures(const std::filesystem::path& valid, const std::filesystem::path& scratch_file,
                                std::uint32_t seed) {
  const std::string bytes = test::read_bytes(valid);
  auto attempt = [&](const std::string& content) {
    test::write_bytes(scratch_file, content);
    try {
      const ReadResult read = read_point_cloud(scratch_file);
      validate(read.cloud, "corrupted file");
      for (const Triangle& triangle : read.triangles)
        for (std::uint32_t vertex : triangle) ASSERT_LT(vertex, read.cloud.size());
    } catch (const Error&) {
    }
  };
  for (std::size_t length = 0; length < bytes.size(); ++length) attempt(bytes.substr(0, length));
  std::mt19937 random(seed);
  for (int trial = 0; trial < 400; ++trial) {
    std::string mutated = bytes;
    const int changes = 1 + static_cast<int>(random() % 4);
    for (int c = 0; c < changes; ++c) {
      const std::size_t at = random() % mutated.size();
      // Digits and 0xFF bytes make lying counts and sizes; random bytes make everything else.
      const auto kind = random() % 3;
      mutated[at] = kind == 0   ? static_cast<char>('0' + random() % 10)
                    : kind == 1 ? '\xff'
                                : static_cast<char>(random());
    }
    attempt(mutated);
  }
}

TEST(PointCloudFile, DamagedFilesFailCleanly) {
  ScratchDir dir;
  PointCloud cloud = test::sample_cloud();
  const std::vector<Triangle> triangles = {{0, 1, 2}, {1, 2, 3}};
  std::uint32_t seed = 1;
  for (PlyFormat format : {PlyFormat::Ascii, PlyFormat::BinaryLittleEndian, PlyFormat::BinaryBigEndian}) {
    write_ply(cloud, triangles, dir.file("valid.ply"), format);
    expect_only_clean_failures(dir.file("valid.ply"), dir.file("damaged.ply"), seed++);
  }
  synthetic::RasterScanOptions options;
  options.points_per_profile = 6;
  options.profiles = 4;
  options.add_intensity = true;
  const PointCloud organized = synthetic::raster_scan(options);
  for (PcdFormat format : {PcdFormat::Ascii, PcdFormat::Binary, PcdFormat::BinaryCompressed}) {
    write_pcd(organized, dir.file("valid.pcd"), format);
    expect_only_clean_failures(dir.file("valid.pcd"), dir.file("damaged.pcd"), seed++);
  }
}

}  // namespace
}  // namespace deflash::io
