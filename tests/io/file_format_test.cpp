// The one decision of a file's format by its extension.
#include <gtest/gtest.h>

#include "deflash/core/error.hpp"
#include "deflash/io/file_format.hpp"

namespace deflash::io {
namespace {

std::string error_of(const std::filesystem::path& path, std::initializer_list<FileFormat> accepted, const std::string& kind) {
  try {
    require_format(path, accepted, kind);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(FileFormat, ByExtensionInAnyLetterCase) {
  EXPECT_EQ(format_by_extension("a/scan.ply"), FileFormat::Ply);
  EXPECT_EQ(format_by_extension("scan.PCD"), FileFormat::Pcd);
  EXPECT_EQ(format_by_extension("part.StL"), FileFormat::Stl);
  EXPECT_EQ(format_by_extension("scan.xyz"), std::nullopt);
  EXPECT_EQ(format_by_extension("scan"), std::nullopt);
  EXPECT_EQ(format_by_extension("scan.ply.gz"), std::nullopt);
  EXPECT_EQ(format_by_extension(".ply"), std::nullopt);  // a hidden file named ".ply" has no extension
}

TEST(FileFormat, OnlyTheAcceptedFormatsPass) {
  EXPECT_EQ(require_format("m.stl", {FileFormat::Stl, FileFormat::Ply}, "mesh"), FileFormat::Stl);
  EXPECT_EQ(point_cloud_format("s.pcd"), FileFormat::Pcd);
  EXPECT_EQ(error_of("m.pcd", {FileFormat::Stl, FileFormat::Ply}, "mesh"),
            "m.pcd: unknown mesh file extension '.pcd' (expected .stl or .ply)");
  EXPECT_EQ(error_of("r.xyz", {FileFormat::Stl, FileFormat::Ply, FileFormat::Pcd}, "reference"),
            "r.xyz: unknown reference file extension '.xyz' (expected .stl, .ply or .pcd)");
  EXPECT_EQ(error_of("scan", {FileFormat::Ply, FileFormat::Pcd}, "point cloud"),
            "scan: no file extension to choose a point cloud format by (expected .ply or .pcd)");
}

}  // namespace
}  // namespace deflash::io
