#pragma once
// Reading and writing triangle meshes: STL (binary and ASCII) and PLY with faces.
//
// Units: STL stores bare numbers. deflash takes them as millimetres, as CAD exports for machining
// nearly always are; a model exported in inches or metres must be converted before it is used.
//
// Reading STL
// - Binary or ASCII is decided by the content, not by the "solid" prefix (many CAD systems write binary
//   files whose 80-byte header starts with "solid"): a file whose size is exactly 84 + 50 * n, n being the
//   facet count at byte 80, is binary; otherwise a file starting with "solid" is parsed as ASCII; anything
//   else is a broken binary file (truncated, or a count that contradicts the size) and an error.
// - STL repeats every corner per facet. Corners with exactly equal coordinates are welded into one vertex
//   (-0 and +0 are equal), so the mesh comes back indexed with its true connectivity, vertices in order of
//   first appearance.
// - The corner order (winding) defines the outward side. A facet's stored normal is not used: CAD writers
//   are unreliable about it (zero, stale or flipped). Facets whose stored normal points against their
//   winding are only counted (MeshReadStats::normals_disagreeing).
// - Degenerate facets are dropped and counted: two welded corners equal, or an area below what float
//   rounding of the corner coordinates can produce (|(b - a) x (c - a)| <= 4 * FLT_EPSILON * largest
//   |coordinate| * longest edge), i.e. corners collinear to float precision. They carry no surface and
//   their normal would be noise.
// - Errors (deflash::Error) start with the file's path and say what is wrong: too short or truncated,
//   facet count contradicting the file size, an unexpected or malformed token with its line number
//   (ASCII), a NaN or infinite coordinate with its facet, no facets at all.
// - Several "solid ... endsolid" blocks in one ASCII file are read as one mesh. Keywords are matched in
//   any letter case.
//
// Reading PLY (read_mesh): the vertices and "face" element via read_ply (polygons fan-triangulated);
// degenerate triangles are dropped and counted as for STL. A PLY without faces, or with a NaN/Inf vertex,
// is an error: a reference model must be a complete surface.
//
// Writing STL: the mesh is checked first (indices in range, finite vertices, at most 2^32 - 1 facets).
// Each facet's normal is written as the unit normal of its winding (0 0 0 for a degenerate one). Binary
// files get an 80-byte header that does not start with "solid"; ASCII numbers are written in their
// shortest form that reads back as the same float, so both formats round-trip exactly. The file is
// written to a temporary sibling and renamed over the target.
//
// frame_id is stored in neither format; read meshes have it empty.
#include <cstddef>
#include <filesystem>
#include <string>

#include "deflash/core/triangle_mesh.hpp"
#include "deflash/io/point_cloud_io.hpp"

namespace deflash::io {

enum class StlFormat { Binary, Ascii };

// What a mesh reader found beyond the mesh itself.
struct MeshReadStats {
  std::string format;                   // "binary STL", "ASCII STL" or "PLY"
  std::size_t triangles_in_file = 0;    // STL facets, or PLY faces after fan triangulation
  std::size_t degenerate_dropped = 0;   // zero-area triangles left out
  std::size_t normals_disagreeing = 0;  // STL facets whose stored normal points against the winding (kept)
  std::size_t corners_welded = 0;       // STL: corners merged into an earlier vertex of equal coordinates
};

TriangleMesh read_stl(const std::filesystem::path& path, MeshReadStats* stats = nullptr);

// By extension (.stl or .ply, any letter case).
TriangleMesh read_mesh(const std::filesystem::path& path, MeshReadStats* stats = nullptr);
// The mesh of a PLY already read with read_ply (same checks as read_mesh), for callers that read a
// PLY once and decide by its content whether it is a mesh; `path` names it in errors.
TriangleMesh mesh_from_ply(ReadResult read, const std::filesystem::path& path, MeshReadStats* stats = nullptr);

void write_stl(const TriangleMesh& mesh, const std::filesystem::path& path, StlFormat format = StlFormat::Binary);

}  // namespace deflash::io
