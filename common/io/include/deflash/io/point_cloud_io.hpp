#pragma once
// Reading and writing point clouds as PLY and PCD files.
//
// Reading
// - Points with a NaN or Inf coordinate are left out and counted in non_finite_dropped; for an organized
//   PCD those are its missing cells. Attribute values are taken as stored: a NaN attribute value on a
//   finite point stays NaN (it is data, e.g. "no intensity measured", not a broken point).
// - Kept as float attributes (named after the property/field): float and double values, and 8/16-bit
//   integers (a float holds them exactly). Not kept, and named in skipped_properties: 32/64-bit integers,
//   lists (PLY) and multi-value fields (PCD COUNT > 1), and PCD's packed rgb/rgba colours. PCD padding
//   fields named "_" are skipped silently.
// - PLY "face" elements become triangles (polygons fan-triangulated) indexing the kept points; faces that
//   touch a dropped vertex are left out. Other PLY elements are skipped.
// - A PCD with HEIGHT > 1 gives an organized cloud; HEIGHT 1 means unordered (the PCD convention, so a
//   one-row grid written to PCD reads back unordered). PLY has no grid: an organized cloud written to PLY
//   reads back unordered.
// - Every failure (missing file, malformed or truncated data, a header that contradicts the data) is a
//   deflash::Error whose message starts with the file's path and says what is wrong. Counts in a header
//   are checked against the file size before anything is reserved.
//
// Writing
// - Every attribute becomes a float property (PLY) or F 4 field (PCD) of its name; its unit travels in a
//   header comment, "comment unit NAME UNIT" (PLY) or "# unit NAME UNIT" (PCD), which the readers
//   understand. Files from other tools simply have no units.
// - frame_id is not stored: neither format has a place for it.
// - The cloud is checked with deflash::validate first; attribute names must be plain words distinct from
//   x, y, z (and, for PCD, from rgb/rgba and "_", which readers take for packed colours and padding).
// - The file is written to a temporary file beside the target and renamed over it on success, so no
//   reader ever sees a half-written file and a failed write leaves any previous file untouched.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/core/triangle_mesh.hpp"

namespace deflash::io {

// Indices into PointCloud::points, corners in the order the file gives them.
using Triangle = TriangleIndices;

struct ReadResult {
  PointCloud cloud;                             // frame_id left empty: the caller knows what the file is
  std::size_t non_finite_dropped = 0;           // points left out for a NaN/Inf coordinate
  std::vector<Triangle> triangles;              // from a PLY "face" element; empty for PCD
  std::vector<std::string> skipped_properties;  // vertex properties / fields not kept, in file order
};

enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };
enum class PcdFormat { Ascii, Binary, BinaryCompressed };

// Chooses the reader by extension, .ply or .pcd in any letter case.
ReadResult read_point_cloud(const std::filesystem::path& path);
ReadResult read_ply(const std::filesystem::path& path);
ReadResult read_pcd(const std::filesystem::path& path);

// Chooses the writer by extension: .ply as binary little-endian PLY, .pcd as binary PCD.
void write_point_cloud(const PointCloud& cloud, const std::filesystem::path& path);

void write_ply(const PointCloud& cloud, const std::filesystem::path& path,
               PlyFormat format = PlyFormat::BinaryLittleEndian);
// A mesh: the triangles become a "face" element of vertex_indices lists after the vertices.
void write_ply(const PointCloud& cloud, const std::vector<Triangle>& triangles, const std::filesystem::path& path,
               PlyFormat format = PlyFormat::BinaryLittleEndian);

// Organized clouds are written organized, WIDTH x HEIGHT with NaN in the missing cells; unordered ones as
// WIDTH = size, HEIGHT = 1.
void write_pcd(const PointCloud& cloud, const std::filesystem::path& path, PcdFormat format = PcdFormat::Binary);

}  // namespace deflash::io
