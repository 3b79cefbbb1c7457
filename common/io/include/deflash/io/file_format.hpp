#pragma once
// The one place that decides a file's format by its name: every reader and writer that chooses by
// extension (read_point_cloud, write_point_cloud, read_mesh, the pipeline's reference reader, the services)
// asks here.
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>

namespace deflash::io {

enum class FileFormat { Ply, Pcd, Stl };

// ".ply", ".pcd", ".stl".
const char* extension_of(FileFormat format);

// The format of a file by its extension, in any letter case; nullopt for no or another extension.
std::optional<FileFormat> format_by_extension(const std::filesystem::path& path);

// The format of `path` when it is one of `accepted`; else Error naming the file, `kind` (what the file is
// for: "point cloud", "mesh", "reference") and the accepted extensions, e.g.
//   "scan.xyz: unknown point cloud file extension '.xyz' (expected .ply or .pcd)".
FileFormat require_format(const std::filesystem::path& path, std::initializer_list<FileFormat> accepted,
                          const std::string& kind);

// Point clouds: .ply or .pcd.
inline FileFormat point_cloud_format(const std::filesystem::path& path) {
  return require_format(path, {FileFormat::Ply, FileFormat::Pcd}, "point cloud");
}

}  // namespace deflash::io
