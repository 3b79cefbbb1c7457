#include "test_parts.hpp"

#include <cmath>
#include <functional>
#include <random>

namespace deflash::registration::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Disk {
  double x, y, r;
};

// A face of the part: area (mm^2) and a sampler returning a point and its normal.
struct Face {
  double area;
  std::function<void(std::mt19937_64&, Point3f&, Point3f&)> sample;
  bool faces_up_or_side;
};

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0, 1)(rng);
}

bool inside_any(const std::vector<Disk>& disks, double x, double y) {
  for (const auto& d : disks)
    if ((x - d.x) * (x - d.x) + (y - d.y) * (y - d.y) < d.r * d.r) return true;
  return false;
}

// A planar face z = const over a polygonal region given by an inside test, minus disks, by rejection.
Face planar_face(double x0, double x1, double y0, double y1, double z, bool up, std::function<bool(double, double)> inside,
                 std::vector<Disk> cut, double area) {
  return Face{area,
              [=](std::mt19937_64& rng, Point3f& p, Point3f& n) {
                for (;;) {
                  const double x = uniform(rng, x0, x1), y = uniform(rng, y0, y1);
                  if (!inside(x, y) || inside_any(cut, x, y)) continue;
                  p = {float(x), float(y), float(z)};
                  n = {0, 0, up ? 1.f : -1.f};
                  return;
                }
              },
              up};
}

// A vertical rectangle wall from (ax, ay) to (bx, by), z in [z0, z1], outward normal given.
Face wall(double ax, double ay, double bx, double by, double z0, double z1, double nx, double ny) {
  const double length = std::hypot(bx - ax, by - ay);
  return Face{length * (z1 - z0),
              [=](std::mt19937_64& rng, Point3f& p, Point3f& n) {
                const double t = uniform(rng, 0, 1), z = uniform(rng, z0, z1);
                p = {float(ax + t * (bx - ax)), float(ay + t * (by - ay)), float(z)};
                n = {float(nx), float(ny), 0};
              },
              true};
}

// A cylinder wall; outward = +1: normal away from the axis (boss), -1: towards it (hole).
Face cylinder_wall(Disk d, double z0, double z1, double outward) {
  return Face{2 * kPi * d.r * (z1 - z0),
              [=](std::mt19937_64& rng, Point3f& p, Point3f& n) {
                const double a = uniform(rng, 0, 2 * kPi), z = uniform(rng, z0, z1);
                p = {float(d.x + d.r * std::cos(a)), float(d.y + d.r * std::sin(a)), float(z)};
                n = {float(outward * std::cos(a)), float(outward * std::sin(a)), 0};
              },
              true};
}

Face disk_face(Disk d, double z, bool up) {
  return Face{kPi * d.r * d.r,
              [=](std::mt19937_64& rng, Point3f& p, Point3f& n) {
                const double a = uniform(rng, 0, 2 * kPi), r = d.r * std::sqrt(uniform(rng, 0, 1));
                p = {float(d.x + r * std::cos(a)), float(d.y + r * std::sin(a)), float(z)};
                n = {0, 0, up ? 1.f : -1.f};
              },
              up};
}

double disks_area(const std::vector<Disk>& disks) {
  double a = 0;
  for (const auto& d : disks) a += kPi * d.r * d.r;
  return a;
}

std::vector<Face> faces_of(Part part) {
  std::vector<Face> f;
  if (part == Part::Plate) {
    // L outline: 120 x 80 minus the corner [100, 120] x [60, 80]; height 20.
    const double h = 20;
    auto inside = [](double x, double y) { return !(x > 100 && y > 60); };
    const std::vector<Disk> holes = {{60, 30, 8}, {100, 15, 5}};
    const Disk boss_a{25, 20, 10}, boss_b{85, 60, 7};
    const double outline_area = 120 * 80 - 20 * 20;
    f.push_back(planar_face(0, 120, 0, 80, 0, false, inside, holes, outline_area - disks_area(holes)));
    f.push_back(planar_face(0, 120, 0, 80, h, true, inside, {holes[0], holes[1], boss_a, boss_b},
                            outline_area - disks_area(holes) - disks_area({boss_a, boss_b})));
    f.push_back(wall(0, 0, 120, 0, 0, h, 0, -1));
    f.push_back(wall(120, 0, 120, 60, 0, h, 1, 0));
    f.push_back(wall(120, 60, 100, 60, 0, h, 0, 1));
    f.push_back(wall(100, 60, 100, 80, 0, h, 1, 0));
    f.push_back(wall(100, 80, 0, 80, 0, h, 0, 1));
    f.push_back(wall(0, 80, 0, 0, 0, h, -1, 0));
    for (const auto& hole : holes) f.push_back(cylinder_wall(hole, 0, h, -1));
    f.push_back(cylinder_wall(boss_a, h, 30, 1));
    f.push_back(disk_face(boss_a, 30, true));
    f.push_back(cylinder_wall(boss_b, h, 26, 1));
    f.push_back(disk_face(boss_b, 26, true));
  } else if (part == Part::Cylinder) {
    const Disk body{0, 0, 50}, hole{15, 10, 8};
    auto inside = [body](double x, double y) { return x * x + y * y < body.r * body.r; };
    const double area = kPi * body.r * body.r - disks_area({hole});
    f.push_back(planar_face(-50, 50, -50, 50, 0, false, inside, {hole}, area));
    f.push_back(planar_face(-50, 50, -50, 50, 30, true, inside, {hole}, area));
    f.push_back(cylinder_wall(body, 0, 30, 1));
    f.push_back(cylinder_wall(hole, 0, 30, -1));
  } else {
    const double h = 20;
    const Disk boss{50, 50, 15};
    auto inside = [](double, double) { return true; };
    f.push_back(planar_face(0, 100, 0, 100, 0, false, inside, {}, 100 * 100));
    f.push_back(planar_face(0, 100, 0, 100, h, true, inside, {boss}, 100 * 100 - disks_area({boss})));
    f.push_back(wall(0, 0, 100, 0, 0, h, 0, -1));
    f.push_back(wall(100, 0, 100, 100, 0, h, 1, 0));
    f.push_back(wall(100, 100, 0, 100, 0, h, 0, 1));
    f.push_back(wall(0, 100, 0, 0, 0, h, -1, 0));
    f.push_back(cylinder_wall(boss, h, 30, 1));
    f.push_back(disk_face(boss, 30, true));
  }
  return f;
}

// The outer side walls carry the flash fin (the parting line at z = 10 mm).
struct Perimeter {
  std::vector<std::array<double, 4>> segments;  // ax, ay, bx, by; outward normal = right of travel
  std::vector<std::array<double, 2>> normals;
  double circle_r = 0;                          // > 0: circular outline centred at the origin
};

Perimeter perimeter_of(Part part) {
  Perimeter p;
  if (part == Part::Plate) {
    p.segments = {{0, 0, 120, 0}, {120, 0, 120, 60}, {120, 60, 100, 60}, {100, 60, 100, 80}, {100, 80, 0, 80}, {0, 80, 0, 0}};
    p.normals = {{0, -1}, {1, 0}, {0, 1}, {1, 0}, {0, 1}, {-1, 0}};
  } else if (part == Part::Cylinder) {
    p.circle_r = 50;
  } else {
    p.segments = {{0, 0, 100, 0}, {100, 0, 100, 100}, {100, 100, 0, 100}, {0, 100, 0, 0}};
    p.normals = {{0, -1}, {1, 0}, {0, 1}, {-1, 0}};
  }
  return p;
}

}  // namespace

SampledSurface sample_part(Part part, std::size_t count, std::uint64_t seed, bool top_only) {
  std::vector<Face> faces = faces_of(part);
  std::vector<double> weights;
  for (const auto& f : faces) weights.push_back(top_only && !f.faces_up_or_side ? 0.0 : f.area);
  std::mt19937_64 rng(seed);
  std::discrete_distribution<std::size_t> pick(weights.begin(), weights.end());
  SampledSurface s;
  s.points.resize(count);
  s.normals.resize(count);
  for (std::size_t i = 0; i < count; ++i) faces[pick(rng)].sample(rng, s.points[i], s.normals[i]);
  return s;
}

std::vector<Point3f> make_scan(Part part, const geometry::Transform& T_reference_to_scan, const ScanOptions& o) {
  std::mt19937_64 rng(o.seed * 7919 + 17);
  const auto flash_count = static_cast<std::size_t>(o.flash_fraction * double(o.points));
  const auto outlier_count = static_cast<std::size_t>(o.outlier_fraction * double(o.points));
  const std::size_t body_count = o.points - flash_count - outlier_count;
  SampledSurface body = sample_part(part, body_count, o.seed, o.top_only);
  std::vector<Point3f> points = std::move(body.points);
  // Flash: a fin 0.3 mm thick around z = 10, protruding 0.1 mm up to a height that varies along the wall.
  const Perimeter per = perimeter_of(part);
  double perimeter_length = 0;
  for (const auto& s : per.segments) perimeter_length += std::hypot(s[2] - s[0], s[3] - s[1]);
  if (per.circle_r > 0) perimeter_length = 2 * kPi * per.circle_r;
  for (std::size_t i = 0; i < flash_count; ++i) {
    const double along = uniform(rng, 0, perimeter_length);
    const double max_height = 0.5 + 2.5 * (0.5 + 0.5 * std::sin(2 * kPi * 3 * along / perimeter_length));
    const double out = uniform(rng, 0.1, std::max(0.1, max_height));
    const double z = 10 + uniform(rng, -0.15, 0.15);
    double x = 0, y = 0;
    if (per.circle_r > 0) {
      const double a = along / per.circle_r;
      x = (per.circle_r + out) * std::cos(a);
      y = (per.circle_r + out) * std::sin(a);
    } else {
      double left = along;
      for (std::size_t k = 0; k < per.segments.size(); ++k) {
        const auto& s = per.segments[k];
        const double length = std::hypot(s[2] - s[0], s[3] - s[1]);
        if (left <= length || k + 1 == per.segments.size()) {
          const double t = std::min(1.0, left / length);
          x = s[0] + t * (s[2] - s[0]) + out * per.normals[k][0];
          y = s[1] + t * (s[3] - s[1]) + out * per.normals[k][1];
          break;
        }
        left -= length;
      }
    }
    points.push_back({float(x), float(y), float(z)});
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(geometry::to_eigen(p));
    hi = hi.cwiseMax(geometry::to_eigen(p));
  }
  for (std::size_t i = 0; i < outlier_count; ++i)
    points.push_back({float(uniform(rng, lo.x() - 20, hi.x() + 20)), float(uniform(rng, lo.y() - 20, hi.y() + 20)),
                      float(uniform(rng, lo.z() - 20, hi.z() + 20))});
  std::normal_distribution<double> noise(0, o.noise_sigma_mm);
  for (auto& p : points) {
    const Eigen::Vector3d q = geometry::to_eigen(p) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p = geometry::to_point(Eigen::Vector3d(T_reference_to_scan.topLeftCorner<3, 3>() * q +
                                           T_reference_to_scan.topRightCorner<3, 1>()));
  }
  std::shuffle(points.begin(), points.end(), rng);  // scanners do not deliver faces one after the other
  return points;
}

geometry::Transform random_pose(std::uint64_t seed, double translation_mm) {
  std::mt19937_64 rng(seed * 104729 + 3);
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));  // normalised Gaussian 4-vector: uniform on SO(3)
  q.normalize();
  geometry::Transform T = geometry::Transform::Identity();
  T.topLeftCorner<3, 3>() = q.toRotationMatrix();
  for (int i = 0; i < 3; ++i) T(i, 3) = uniform(rng, -translation_mm, translation_mm);
  return T;
}

}  // namespace deflash::registration::testing
