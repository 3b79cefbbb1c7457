#include "deflash/io/point_cloud_io.hpp"
#include "deflash/pathfit/path_image.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/segmentation/height_map.hpp"

namespace deflash::pipeline {

std::vector<std::filesystem::path> write_outputs(const Result& result, const std::filesystem::path& directory,
                                                 const PipelineOptions& options) {
  std::vector<std::filesystem::path> written;
  // An earlier run's files would sit next to this report as if they were its own: remove them, the
  // report first (a reader that finds no report knows the directory is being written).
  for (const char* name : {"report.json", "flash.ply", "heightmap.png", "path.png"}) {
    std::error_code ignored;
    std::filesystem::remove(directory / name, ignored);
  }
  if (result.segmentation) {
    const auto file = directory / "flash.ply";
    io::write_ply(flash_cloud(result), file);
    written.push_back(file);
  }
  if (options.output.write_images && result.segmentation) {
    const auto file = directory / "heightmap.png";
    segmentation::ImageProjection projection;
    projection.origin_mm = result.projection.origin;
    projection.u = result.projection.u;
    projection.v = result.projection.v;
    segmentation::write_height_map_png(file.string(), result.scan.points, result.segmentation->classes,
                                       result.signed_distance_mm, projection, options.output.image_mm_per_pixel);
    written.push_back(file);
  }
  if (options.output.write_images && result.path && result.contour) {
    const auto file = directory / "path.png";
    pathfit::write_path_png(file.string(), body_points(result), result.projection, *result.contour, result.fitting_points_scan,
                            *result.path, options.output.image_mm_per_pixel);
    written.push_back(file);
  }
  // The report last: when it is there, everything it describes is there too.
  const auto report_file = directory / "report.json";
  write_report(result.report, report_file.string());
  written.push_back(report_file);
  return written;
}

}  // namespace deflash::pipeline
