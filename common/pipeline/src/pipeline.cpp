#include "deflash/pipeline/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "deflash/io/stl.hpp"
#include "deflash/mesh/mesh_surface.hpp"
#include "deflash/mesh/sampling.hpp"
#include "deflash/pipeline/summary.hpp"

namespace deflash::pipeline {

class ReferenceModel {
 public:
  ReferenceInfo info;
  std::vector<Point3f> points, normals;   // reference frame
  std::unique_ptr<geometry::Surface> surface;  // exact mesh or local-plane point surface
  registration::PreparedReference prepared;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // of the bounds, reference frame
};

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string lowercase_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

Eigen::Vector3d bounds_centre(const std::vector<Point3f>& points) {
  Eigen::Vector3d lo = geometry::to_eigen(points.front()), hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(geometry::to_eigen(p));
    hi = hi.cwiseMax(geometry::to_eigen(p));
  }
  return (lo + hi) / 2;
}

ReferenceHandle finish(std::unique_ptr<ReferenceModel> model, const PipelineOptions& options) {
  model->centre = bounds_centre(model->points);
  model->prepared = registration::prepare_reference(model->points, model->normals, options.registration);
  model->info.points = model->points.size();
  return ReferenceHandle(std::move(model));
}

// Normals of a point reference: taken from nx/ny/nz when the file has them (CAD exports usually do),
// else fitted (PCA) and oriented outward.
std::vector<Point3f> reference_normals(const PointCloud& cloud, const PipelineOptions& options, bool& estimated) {
  const PointAttribute* nx = cloud.find_attribute("nx");
  const PointAttribute* ny = cloud.find_attribute("ny");
  const PointAttribute* nz = cloud.find_attribute("nz");
  std::vector<Point3f> normals(cloud.size());
  if (nx && ny && nz) {
    estimated = false;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      Eigen::Vector3d n(nx->values[i], ny->values[i], nz->values[i]);
      require(n.allFinite() && n.norm() > 1e-6, "reference normal " + std::to_string(i) + " is zero or not finite");
      normals[i] = geometry::to_point(Eigen::Vector3d(n.normalized()));
    }
    return normals;
  }
  estimated = true;
  const geometry::KdTree tree(cloud.points);
  normals = geometry::estimate_normals(cloud.points, tree, options.reference.normal_neighbours);
  geometry::orient_outward(normals, cloud.points, tree);
  return normals;
}

// The axis-perpendicular direction of the projection, fixed to the part: images of different scans of the
// same part look the same whatever the pose.
pathfit::ProjectionFrame part_projection(const ReferenceModel& reference, const Eigen::Matrix4d& T_reference_to_scan,
                                         const PipelineOptions& options) {
  const Eigen::Matrix3d R = T_reference_to_scan.topLeftCorner<3, 3>();
  const Eigen::Vector3d axis_reference = options.reference.part_axis.normalized();
  Eigen::Vector3d u_reference = Eigen::Vector3d::UnitX() - axis_reference.x() * axis_reference;
  if (u_reference.norm() < 0.3) u_reference = Eigen::Vector3d::UnitY() - axis_reference.y() * axis_reference;
  pathfit::ProjectionFrame frame;
  frame.axis = (R * axis_reference).normalized();
  frame.u = (R * u_reference.normalized()).normalized();
  frame.v = frame.axis.cross(frame.u).normalized();
  frame.origin = T_reference_to_scan.topLeftCorner<3, 3>() * reference.centre + T_reference_to_scan.topRightCorner<3, 1>();
  return frame;
}

HeightSummary summary_of(const segmentation::HeightStatistics& h) {
  return HeightSummary{h.count, h.mean_mm, h.std_mm, h.max_mm, h.p95_mm};
}

void fail(Result& result, const std::string& stage, const std::string& reason) {
  result.report.status = "failed";
  result.report.failed_stage = stage;
  result.report.failure = reason;
}

}  // namespace

ReferenceHandle make_reference(const TriangleMesh& mesh, const PipelineOptions& options, const std::string& label) {
  auto model = std::make_unique<ReferenceModel>();
  model->info.file = label;
  model->info.kind = "mesh";
  model->info.triangles = mesh.triangles.size();
  auto sampled = mesh::sample_surface(mesh, options.reference.mesh_sample_points, options.reference.mesh_sample_seed);
  model->points = std::move(sampled.points);
  model->normals = std::move(sampled.normals);
  model->surface = std::make_unique<mesh::MeshSurface>(mesh);
  return finish(std::move(model), options);
}

ReferenceHandle make_reference(const PointCloud& cloud, const PipelineOptions& options, const std::string& label) {
  require(cloud.size() >= 100, label + ": a reference needs at least 100 points, it has " + std::to_string(cloud.size()));
  auto model = std::make_unique<ReferenceModel>();
  model->info.file = label;
  model->info.kind = "points";
  model->points = cloud.points;
  model->normals = reference_normals(cloud, options, model->info.normals_estimated);
  model->surface = std::make_unique<segmentation::PointCloudSurface>(model->points, model->normals, options.surface);
  return finish(std::move(model), options);
}

ReferenceHandle load_reference(const std::filesystem::path& file, const PipelineOptions& options) {
  const std::string ext = lowercase_extension(file);
  const std::string label = file.string();
  if (ext == ".stl") return make_reference(io::read_stl(file), options, label);
  if (ext == ".ply") {
    // One read decides: a PLY with faces is a mesh (zero-area faces carry no surface and are skipped by
    // the sampling and the distance search), one without is a point reference.
    io::ReadResult read = io::read_ply(file);
    if (read.triangles.empty()) return make_reference(read.cloud, options, label);
    TriangleMesh mesh;
    mesh.vertices = std::move(read.cloud.points);
    mesh.triangles = std::move(read.triangles);
    return make_reference(mesh, options, label);
  }
  if (ext == ".pcd") return make_reference(io::read_pcd(file).cloud, options, label);
  throw Error(label + ": unknown reference format '" + ext + "' (expected .stl, .ply or .pcd)");
}

const ReferenceInfo& info(const ReferenceModel& model) { return model.info; }

PointCloud load_scan(const std::filesystem::path& file) {
  PointCloud scan = io::read_point_cloud(file).cloud;
  scan.frame_id = "scan";
  return scan;
}

Result run(const ReferenceModel& reference, PointCloud scan, const PipelineOptions& options) {
  Result result;
  Report& report = result.report;
  report.reference_file = reference.info.file;
  report.reference_kind = reference.info.kind;
  report.reference_points = reference.info.points;
  report.scan_points = scan.size();
  result.scan = std::move(scan);
  const std::vector<Point3f>& points = result.scan.points;
  const auto run_start = Clock::now();

  // Registration, and its gate: a path is only ever made for a scan that fits the reference.
  auto start = Clock::now();
  registration::RegistrationResult registered;
  try {
    registered = registration::register_to_scan(reference.prepared, points, options.registration);
  } catch (const Error& e) {
    set_timing(report, "registration", ms_since(start));
    fail(result, "registration", e.what());
    return result;
  }
  set_timing(report, "registration", ms_since(start));
  RegistrationReport& r = report.registration.emplace();
  r.transform_reference_to_scan = registered.T_reference_to_scan;
  r.fitness = registered.fine.fitness;
  r.inlier_rmse_mm = registered.fine.inlier_rmse_mm;
  r.icp_iterations = registered.fine.iterations;
  r.coarse_fitness = registered.coarse.fitness;
  r.coarse_inlier_rmse_mm = registered.coarse.inlier_rmse_mm;
  r.accepted = registered.accepted;
  r.rejection_reason = registered.rejection_reason;
  if (!registered.accepted) {
    fail(result, "registration", registered.rejection_reason);
    return result;
  }
  const Eigen::Matrix4d T_reference_to_scan = registered.T_reference_to_scan;
  const Eigen::Matrix4d T_scan_to_reference = geometry::inverse_rigid(T_reference_to_scan);

  // Segmentation: every scan point's signed distance to the reference surface, then classes and regions.
  start = Clock::now();
  try {
    result.signed_distance_mm =
        segmentation::signed_distances(*reference.surface, geometry::apply(T_scan_to_reference, points));
    result.segmentation = segmentation::segment_flash(points, result.signed_distance_mm, options.segmentation);
  } catch (const Error& e) {
    set_timing(report, "segmentation", ms_since(start));
    fail(result, "segmentation", e.what());
    return result;
  }
  set_timing(report, "segmentation", ms_since(start));

  // Heights: the flash points' signed distances (outward positive), overall and per region.
  start = Clock::now();
  const segmentation::FlashSegmentation& seg = *result.segmentation;
  FlashReport& flash = report.flash.emplace();
  flash.points = seg.flash.size();
  flash.candidates = seg.candidates;
  flash.outliers_removed = seg.outliers.size();
  flash.deficit_points = seg.deficit.size();
  flash.tolerance_mm = options.segmentation.tolerance_mm;
  flash.height = summary_of(seg.height);
  for (const auto& region : seg.regions) {
    RegionReport& out = flash.regions.emplace_back();
    out.id = int(region.id);
    out.height = summary_of(region.height);
    out.centroid_scan_mm = region.centroid_mm;
    out.bounds_min_scan_mm = geometry::to_eigen(region.bounds.min);
    out.bounds_max_scan_mm = geometry::to_eigen(region.bounds.max);
  }
  std::vector<Point3f> flash_points;
  std::vector<float> flash_heights;
  flash_points.reserve(seg.flash.size());
  flash_heights.reserve(seg.flash.size());
  for (std::uint32_t i : seg.flash) {
    flash_points.push_back(points[i]);
    flash_heights.push_back(result.signed_distance_mm[i]);
  }
  set_timing(report, "heights", ms_since(start));

  // Contour of the body, lifted onto the flash root and snapped onto the registered reference surface.
  start = Clock::now();
  result.projection = part_projection(reference, T_reference_to_scan, options);
  if (flash_points.size() < 3) {
    // Nothing to grind is a result, not a failure: the report says so and carries no path.
    set_timing(report, "contour", ms_since(start));
    set_timing(report, "total", ms_since(run_start));
    report.note = "no flash above the tolerance of " + std::to_string(options.segmentation.tolerance_mm) +
                  " mm: nothing to grind, no path";
    return result;
  }
  try {
    std::vector<Point3f> body;
    body.reserve(seg.body.size());
    for (std::uint32_t i : seg.body) body.push_back(points[i]);
    result.contour = pathfit::trace_body_contour(body, result.projection, options.contour);
    const pathfit::ClosestOnBody closest_on_body = [&](const Eigen::Vector3d& p_scan) {
      const Eigen::Vector3d p_reference =
          T_scan_to_reference.topLeftCorner<3, 3>() * p_scan + T_scan_to_reference.topRightCorner<3, 1>();
      geometry::SurfacePoint hit = reference.surface->closest(geometry::to_point(p_reference));
      hit.point = T_reference_to_scan.topLeftCorner<3, 3>() * hit.point + T_reference_to_scan.topRightCorner<3, 1>();
      hit.normal = T_reference_to_scan.topLeftCorner<3, 3>() * hit.normal;
      return hit;
    };
    result.lifted = pathfit::lift_contour(*result.contour, result.projection, flash_points, flash_heights, options.lift,
                                          options.snap_contour_to_reference ? &closest_on_body : nullptr);
  } catch (const Error& e) {
    set_timing(report, "contour", ms_since(start));
    fail(result, "contour", e.what());
    return result;
  }
  set_timing(report, "contour", ms_since(start));

  // Fitting and verification sets, cubic B-spline through the fitting points.
  start = Clock::now();
  pathfit::FitSplit split;
  std::vector<double> parameters;
  try {
    split = pathfit::split_fitting_verification(*result.lifted, options.split);
    result.path = pathfit::interpolate_cubic(split.fitting_points, true, &parameters);
  } catch (const Error& e) {
    set_timing(report, "fit", ms_since(start));
    fail(result, "fit", e.what());
    return result;
  }
  result.fitting_points_scan = split.fitting_points;
  set_timing(report, "fit", ms_since(start));

  start = Clock::now();
  pathfit::Validation validation;
  try {
    validation = pathfit::validate_path(*result.path, split.verification_points, options.validation);
  } catch (const Error& e) {
    set_timing(report, "validation", ms_since(start));
    fail(result, "validation", e.what());
    return result;
  }
  set_timing(report, "validation", ms_since(start));

  PathReport& path = report.path.emplace();
  const pathfit::Nurbs& curve = *result.path;
  path.degree = curve.degree;
  path.closed = curve.closed;
  path.knots = curve.knots;
  path.control_points = curve.control_points;
  path.weights = curve.weights;
  path.domain_begin = curve.domain_begin;
  path.domain_end = curve.domain_end;
  path.fitting_points = split.fitting_points;
  path.fitting_parameters = parameters;
  path.length_mm = result.lifted->length_mm;
  path.contour_points = result.lifted->points_scan.size();
  path.contour_points_snapped = result.lifted->snapped_count;
  path.contour_arc_length_mm = result.lifted->arc_length_mm;
  path.contour_flash_height_mm = result.lifted->flash_height_mm;
  path.validation.verification_points = split.verification_points.size();
  path.validation.e_avg_mm = validation.e_avg_mm;
  path.validation.e_rms_mm = validation.e_rms_mm;
  path.validation.e_max_mm = validation.e_max_mm;
  set_timing(report, "total", ms_since(run_start));
  return result;
}

PointCloud flash_cloud(const Result& result) {
  PointCloud cloud;
  cloud.frame_id = "scan";
  PointAttribute height{"height", "mm", {}};
  if (result.segmentation) {
    cloud.points.reserve(result.segmentation->flash.size());
    for (std::uint32_t i : result.segmentation->flash) {
      cloud.points.push_back(result.scan.points[i]);
      height.values.push_back(result.signed_distance_mm[i]);
    }
  }
  cloud.attributes.push_back(std::move(height));
  return cloud;
}

}  // namespace deflash::pipeline
