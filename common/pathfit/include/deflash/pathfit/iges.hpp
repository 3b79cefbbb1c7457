#pragma once
// IGES 5.3 export of B-spline curves and surfaces, for CAD systems that check or reuse the grinding paths.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "deflash/pathfit/bspline_surface.hpp"
#include "deflash/pathfit/nurbs.hpp"

namespace deflash::pathfit {

struct IgesModel {
  std::vector<std::pair<std::string, Nurbs>> curves;             // label (<= 8 chars used in the DE entity label field), curve in mm
  std::vector<std::pair<std::string, BsplineSurface>> surfaces;
  std::string product = "deflash";     // product id / file name in the global section
  std::string author, organization;
  std::string timestamp_utc;           // "YYYYMMDD.HHMMSS"; empty: now. Tests pass a fixed one for byte-identical output.
};
// IGES 5.3 text: Start, Global (units 2 = mm, "2HMM", version 11), Directory Entry and Parameter Data sections,
// Terminate; 80-column records with section letter and sequence number; entities 126 (rational B-spline curve,
// PROP flags planar/closed/polynomial/periodic set truthfully) and 128 (rational B-spline surface, polynomial flag 1
// when all weights are 1), parameter ranges from the knots. Hollerith strings for text. Error for invalid curves/surfaces.
std::string iges_text(const IgesModel& model);
void write_iges(const IgesModel& model, const std::filesystem::path& path);  // atomic: temp file + rename; Error naming the path

}  // namespace deflash::pathfit
