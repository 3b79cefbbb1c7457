#include "deflash/kinematics/collision.hpp"

#include <memory>

#include <fcl/fcl.h>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "internal.hpp"

namespace deflash::kinematics {
namespace {




// A capsule between two points, inflated by `extra`, as an FCL object (FCL capsules lie along z, centred).
std::unique_ptr<fcl::CollisionObjectd> capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const Eigen::Vector3d axis = b - a;
  const double length = axis.norm();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = (a + b) / 2;
  if (length > 1e-9) T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length).toRotationMatrix();
  std::shared_ptr<fcl::CollisionGeometryd> shape;
  if (length > 1e-9) shape = std::make_shared<fcl::Capsuled>(radius, length);
  else shape = std::make_shared<fcl::Sphered>(radius);
  return std::make_unique<fcl::CollisionObjectd>(shape, T);
}

bool collide(fcl::CollisionObjectd& a, fcl::CollisionObjectd& b) {
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&a, &b, request, result);
  return result.isCollision();
}

}  // namespace

void arm_capsules(const RobotModel& m, const Joints& q, std::vector<Eigen::Vector3d>& points, std::vector<double>& radii) {
  points.clear();
  radii.clear();
  if (m.family == Family::ur) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (std::size_t i = 0; i < 6; ++i) {
      T = T * dh(q[i], m.d_mm[i], m.a_mm[i], kUrAlpha[i]);
      points.push_back(T.translation());
    }
    // Upper arm, forearm, wrist 1, wrist 2, wrist 3 (radii: the arm tubes and joint housings, roughly).
    const double scale = std::abs(m.a_mm[1]) > 500 ? 1.2 : 1.0;  // the UR10e's are larger
    radii = {55 * scale, 45 * scale, 45 * scale, 45 * scale, 40 * scale};
    return;
  }
  const Joints t = [&] {
    Joints out{};
    for (std::size_t i = 0; i < 6; ++i) out[i] = m.sign[i] * q[i] - m.offset_rad[i];
    return out;
  }();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ(), y = Eigen::Vector3d::UnitY();
  const Eigen::Isometry3d A1 = about(Eigen::Vector3d::Zero(), z, t[0]);
  const Eigen::Isometry3d A2 = A1 * about(Eigen::Vector3d(m.a1, m.b, m.c1), y, t[1]);
  const Eigen::Isometry3d A3 = A2 * about(Eigen::Vector3d(m.a1, m.b, m.c1 + m.c2), y, t[2]);
  const double xw = m.a1 + m.a2, zw = m.c1 + m.c2 + m.c3;
  const Eigen::Isometry3d flange = forward(m, q);
  points = {A1 * Eigen::Vector3d(m.a1, m.b, m.c1), A2 * Eigen::Vector3d(m.a1, m.b, m.c1 + m.c2),
            A3 * Eigen::Vector3d(xw, m.b, m.c1 + m.c2), A3 * Eigen::Vector3d(xw, m.b, zw), flange.translation()};
  // Upper arm, elbow offset, forearm, wrist (IRB 4600-class sizes, roughly; smaller arms scaled by c2).
  const double scale = m.c2 / 900;
  radii = {160 * scale, 130 * scale, 120 * scale, 90 * scale};
}

CollisionResult check_collisions(const RobotModel& model, const ReachResult& reach, const CollisionTool& tool,
                                 const CollisionScene& scene, const CollisionOptions& o,
                                 const std::vector<std::string>& labels) {
  require(o.clearance_mm >= 0 && o.pose_stride >= 1, "collision: clearance must be >= 0 mm and the stride >= 1");
  std::vector<std::pair<std::string, std::unique_ptr<fcl::CollisionObjectd>>> obstacles;
  for (const Box& b : scene.boxes) {
    require(b.size_mm.minCoeff() > 0, "collision: box " + b.name + " has a size <= 0 mm");
    obstacles.emplace_back(b.name, std::make_unique<fcl::CollisionObjectd>(
                                       std::make_shared<fcl::Boxd>(b.size_mm.x(), b.size_mm.y(), b.size_mm.z()),
                                       b.T_box_to_base));
  }
  const std::size_t fixtures = obstacles.size();
  if (!scene.part_triangles.empty()) {
    auto mesh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Vector3d> vertices(scene.part_vertices_base.begin(), scene.part_vertices_base.end());
    std::vector<fcl::Triangle> triangles;
    for (const Eigen::Vector3i& t : scene.part_triangles) {
      require(t.minCoeff() >= 0 && std::size_t(t.maxCoeff()) < vertices.size(), "collision: a part triangle's index is out of range");
      triangles.emplace_back(std::size_t(t.x()), std::size_t(t.y()), std::size_t(t.z()));
    }
    mesh->beginModel();
    mesh->addSubModel(vertices, triangles);
    mesh->endModel();
    obstacles.emplace_back("part", std::make_unique<fcl::CollisionObjectd>(mesh, Eigen::Isometry3d::Identity()));
  }
  CollisionResult result;
  if (obstacles.empty()) return result;
  // Broad phase: the obstacles' bounding boxes, once.
  std::vector<fcl::AABBd> obstacle_boxes;
  for (auto& [name, object] : obstacles) {
    (void)name;
    object->computeAABB();
    obstacle_boxes.push_back(object->getAABB());
  }
  const char* link_names_ur[] = {"upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3"};
  const char* link_names_opw[] = {"upper arm", "elbow", "forearm", "wrist"};
  const Eigen::Vector3d tcp_in_flange = tool.T_flange_to_tcp.translation();
  const double tool_length = tcp_in_flange.norm();
  const double wheel_keep_off = tool.wheel_radius_mm + o.clearance_mm;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> radii;
  for (std::size_t k = 0; k < reach.joints.size(); ++k) {
    const auto& poses = reach.joints[k];
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (i % o.pose_stride != 0 && i + 1 != poses.size()) continue;
      ++result.poses_checked;
      arm_capsules(model, poses[i], points, radii);
      const Eigen::Isometry3d flange = forward(model, poses[i]);
      const Eigen::Isometry3d tcp = flange * tool.T_flange_to_tcp;
      struct Body {
        std::string name;
        std::unique_ptr<fcl::CollisionObjectd> object;
        bool against_part;
      };
      std::vector<Body> bodies;
      for (std::size_t l = 0; l < radii.size(); ++l)
        bodies.push_back({model.family == Family::ur ? link_names_ur[l] : link_names_opw[l],
                          capsule(points[l], points[l + 1], radii[l] + o.clearance_mm), true});
      // The body's rounded end (its radius) stops wheel_radius + clearance short of the TCP too.
      const double body_end = tool_length - wheel_keep_off - (tool.tool_radius_mm + o.clearance_mm);
      if (body_end > 0) {
        const Eigen::Vector3d end = flange * (tcp_in_flange * (body_end / tool_length));
        bodies.push_back({"tool body", capsule(flange.translation(), end, tool.tool_radius_mm + o.clearance_mm), true});
      }
      const Eigen::Vector3d wheel_centre = tcp * Eigen::Vector3d(0, 0, -tool.wheel_radius_mm);
      bodies.push_back({"wheel", capsule(wheel_centre, wheel_centre, tool.wheel_radius_mm + o.clearance_mm), false});
      for (Body& body : bodies) {
        body.object->computeAABB();
        const fcl::AABBd& box = body.object->getAABB();
        for (std::size_t b = 0; b < obstacles.size(); ++b) {
          if (!body.against_part && b >= fixtures) continue;
          if (!box.overlap(obstacle_boxes[b])) continue;
          if (collide(*body.object, *obstacles[b].second)) {
            result.ok = false;
            result.segment = k;
            result.pose = i;
            result.reason = (k < labels.size() ? labels[k] + ", " : std::string()) + "pose " + std::to_string(i + 1) +
                            ": the " + body.name + " comes within " + format_number(o.clearance_mm) + " mm of the " +
                            obstacles[b].first;
            return result;
          }
        }
      }
    }
  }
  return result;
}

}  // namespace deflash::kinematics
