#pragma once
// Checks of a fitted path against evidence it was not fitted to. E_avg/E_rms/E_max compare the curve with
// held-back points of the same lifted contour, so a contour that went wrong (climbed a wall to an edge,
// followed specks) passes them; these compare it with what the part must look like instead:
// - the parting plane fitted to the fin at the contour: the path must stay near it along the axis;
// - the silhouette: lifted onto that plane, the body's outline has a known 3D length; a path that wanders
//   up and down the wall is longer;
// - the registered reference body: the path runs on its wall, not in the air or inside it.
// Each check has a gate; the first that fails gives the reason.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "deflash/pathfit/contour.hpp"
#include "deflash/pathfit/lift.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/pathfit/validation.hpp"

namespace deflash::pathfit {

struct PathEvidence {
  std::size_t samples = 0;
  double parting_distance_max_mm = 0, parting_distance_rms_mm = 0;  // axial, scan frame
  double outline_length_mm = 0;  // the silhouette contour lifted onto the parting plane (3D)
  double path_length_mm = 0;     // of the curve (3D)
  double length_excess = 0;      // path / outline - 1 (signed)
  double off_body_max_mm = -1;   // -1: no body to compare with
  bool passed = true;
  std::string failure;           // the first failed check, with its value and limit
};

// The limits are ValidationOptions' max_parting_distance_mm, max_length_excess and max_off_body_mm;
// `closest_on_body` may be null (the off-body check is then skipped). Throws Error for an invalid curve
// or options.
PathEvidence check_path_evidence(const Nurbs& curve, const Contour& contour, const LiftedContour& lifted,
                                 const ProjectionFrame& frame, const ClosestOnBody* closest_on_body,
                                 const ValidationOptions& options = {});

}  // namespace deflash::pathfit
