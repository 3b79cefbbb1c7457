// IGES 5.3 writer (US PRO/IPO-100, sections 2.2 file structure and 4.23/4.24 entities 126 and 128).
#include "deflash/pathfit/iges.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <ctime>
#include <fstream>
#include <system_error>

#include <Eigen/Eigenvalues>

#include "deflash/core/error.hpp"

namespace deflash::pathfit {
namespace {

constexpr std::size_t kDataColumns = 72;       // Start/Global records: text in 1-72
constexpr std::size_t kParameterColumns = 64;  // Parameter Data records: data in 1-64, DE pointer in 66-72
// Flags (planar, closed) are geometric facts about values that went through floating point; judge them
// relative to the model size.
constexpr double kRelativeTolerance = 1e-9;

// Shortest decimal that reads back to the same double, as an IGES real (always with a point, E exponent).
std::string real(double x) {
  if (x == 0) return "0.0";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, x);
  std::string s(buffer, result.ptr);
  const std::size_t e = s.find('e');
  std::string mantissa = s.substr(0, e), exponent = e == std::string::npos ? "" : s.substr(e + 1);
  if (mantissa.find('.') == std::string::npos) mantissa += ".0";
  return exponent.empty() ? mantissa : mantissa + "E" + exponent;
}

std::string integer(long x) { return std::to_string(x); }

void require_text(const std::string& text, const std::string& what) {
  for (const char c : text)
    if (c < 32 || c > 126) throw Error("iges: " + what + " '" + text + "' contains a character that is not printable ASCII");
}

// Hollerith string nHtext; an empty string is an empty (defaulted) field.
std::string hollerith(const std::string& text) { return text.empty() ? "" : std::to_string(text.size()) + "H" + text; }

std::string right(const std::string& s, std::size_t width) {
  return s.size() >= width ? s.substr(0, width) : std::string(width - s.size(), ' ') + s;
}

// Section letter and 7-digit sequence number (columns 73-80, and the fields of the Terminate record).
std::string sequence(char section, std::size_t number) {
  const std::string digits = std::to_string(number);
  if (digits.size() > 7) throw Error("iges: more than 9999999 records in section " + std::string(1, section));
  return section + std::string(7 - digits.size(), '0') + digits;
}

// Free-format values joined with ',' and ended with ';', packed into lines of `width` columns. A token
// never straddles two lines unless it is longer than a whole line (long strings): then it fills lines
// completely, so that a reader concatenating the data fields gets it back unchanged.
std::vector<std::string> pack(const std::vector<std::string>& values, std::size_t width) {
  std::vector<std::string> lines(1);
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::string token = values[i] + (i + 1 < values.size() ? ',' : ';');
    if (lines.back().size() + token.size() > width && token.size() <= width && !lines.back().empty())
      lines.emplace_back();
    while (lines.back().size() + token.size() > width) {
      const std::size_t room = width - lines.back().size();
      lines.back() += token.substr(0, room);
      token.erase(0, room);
      lines.emplace_back();
    }
    lines.back() += token;
  }
  if (lines.back().empty()) lines.pop_back();
  return lines;
}

std::string timestamp_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y%m%d.%H%M%S", &utc);
  return buffer;
}

void require_timestamp(const std::string& t) {
  bool ok = t.size() == 15 && t[8] == '.';
  for (std::size_t i = 0; ok && i < t.size(); ++i) ok = i == 8 || (t[i] >= '0' && t[i] <= '9');
  require(ok, "iges: timestamp_utc '" + t + "' is not YYYYMMDD.HHMMSS");
}

double extent_of(const std::vector<Eigen::Vector3d>& points) {
  double e = 0;
  for (const auto& p : points) e = std::max(e, (p - points.front()).norm());
  return std::max(e, 1.0);
}

// Unit normal of the plane holding all points, or nothing when they are not coplanar.
bool plane_normal(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d& normal) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : points) covariance += (p - centroid) * (p - centroid).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  normal = solver.eigenvectors().col(0).normalized();
  const double tolerance = kRelativeTolerance * extent_of(points);
  for (const auto& p : points)
    if (std::abs((p - centroid).dot(normal)) > tolerance) return false;
  return true;
}

bool equal_weights(const std::vector<double>& w) {
  return std::all_of(w.begin(), w.end(), [&](double x) { return x == w.front(); });
}

std::vector<std::string> curve_parameters(const Nurbs& c) {
  const long K = static_cast<long>(c.control_points.size()) - 1;
  Eigen::Vector3d normal;
  const bool planar = plane_normal(c.control_points, normal);
  // The periodic (unclamped) knots of closed curves go out as they are: with V0..V1 = domain the standard
  // B-spline formula of entity 126 evaluates exactly the curve deflash evaluates.
  const Eigen::Vector3d start = c.evaluate(c.domain_begin);
  const Eigen::Vector3d end = c.closed ? start : c.evaluate(c.domain_end);
  const bool closed = c.closed || (end - start).norm() <= kRelativeTolerance * extent_of(c.control_points);
  std::vector<std::string> v{"126", integer(K), integer(c.degree), planar ? "1" : "0", closed ? "1" : "0",
                             equal_weights(c.weights) ? "1" : "0", c.closed ? "1" : "0"};
  for (const double k : c.knots) v.push_back(real(k));
  for (const double w : c.weights) v.push_back(real(w));
  for (const auto& p : c.control_points)
    for (int d = 0; d < 3; ++d) v.push_back(real(p[d]));
  v.push_back(real(c.domain_begin));
  v.push_back(real(c.domain_end));
  for (int d = 0; d < 3; ++d) v.push_back(real(planar ? normal[d] : 0.0));
  return v;
}

std::vector<std::string> surface_parameters(const BsplineSurface& s) {
  const double tolerance = kRelativeTolerance * extent_of(s.control_points);
  const auto idx = [&](int iu, int iv) { return static_cast<std::size_t>(iu + s.count_u * iv); };
  // Clamped knots: the boundary curves S(0, v), S(1, v) are the first and last control rows.
  bool closed_u = true, closed_v = true;
  for (int iv = 0; iv < s.count_v; ++iv)
    closed_u = closed_u && (s.control_points[idx(0, iv)] - s.control_points[idx(s.count_u - 1, iv)]).norm() <= tolerance &&
               s.weights[idx(0, iv)] == s.weights[idx(s.count_u - 1, iv)];
  for (int iu = 0; iu < s.count_u; ++iu)
    closed_v = closed_v && (s.control_points[idx(iu, 0)] - s.control_points[idx(iu, s.count_v - 1)]).norm() <= tolerance &&
               s.weights[idx(iu, 0)] == s.weights[idx(iu, s.count_v - 1)];
  std::vector<std::string> v{"128",
                             integer(s.count_u - 1),
                             integer(s.count_v - 1),
                             integer(s.degree_u),
                             integer(s.degree_v),
                             closed_u ? "1" : "0",
                             closed_v ? "1" : "0",
                             equal_weights(s.weights) ? "1" : "0",
                             "0",
                             "0"};
  for (const double k : s.knots_u) v.push_back(real(k));
  for (const double k : s.knots_v) v.push_back(real(k));
  for (const double w : s.weights) v.push_back(real(w));  // u index fastest, as 128 lists W(i, j)
  for (const auto& p : s.control_points)
    for (int d = 0; d < 3; ++d) v.push_back(real(p[d]));
  v.push_back(real(s.knots_u.front()));
  v.push_back(real(s.knots_u.back()));
  v.push_back(real(s.knots_v.front()));
  v.push_back(real(s.knots_v.back()));
  return v;
}

struct Entity {
  int type;
  std::string label;
  std::vector<std::string> parameters;
};

}  // namespace

std::string iges_text(const IgesModel& model) {
  require_text(model.product, "product");
  require_text(model.author, "author");
  require_text(model.organization, "organization");
  const std::string timestamp = model.timestamp_utc.empty() ? timestamp_now() : model.timestamp_utc;
  require_timestamp(timestamp);

  std::vector<Entity> entities;
  double max_coordinate = 0;
  auto track = [&](const std::vector<Eigen::Vector3d>& points) {
    for (const auto& p : points) max_coordinate = std::max(max_coordinate, p.cwiseAbs().maxCoeff());
  };
  for (std::size_t i = 0; i < model.curves.size(); ++i) {
    const auto& [label, curve] = model.curves[i];
    const std::string name = "curve " + std::to_string(i) + " '" + label + "'";
    require_text(label, name + " label");
    try {
      check(curve);
    } catch (const Error& e) {
      throw Error("iges: " + name + ": " + e.what());
    }
    track(curve.control_points);
    entities.push_back({126, label.substr(0, 8), curve_parameters(curve)});
  }
  for (std::size_t i = 0; i < model.surfaces.size(); ++i) {
    const auto& [label, surface] = model.surfaces[i];
    const std::string name = "surface " + std::to_string(i) + " '" + label + "'";
    require_text(label, name + " label");
    try {
      check(surface);
    } catch (const Error& e) {
      throw Error("iges: " + name + ": " + e.what());
    }
    track(surface.control_points);
    entities.push_back({128, label.substr(0, 8), surface_parameters(surface)});
  }

  std::string out;
  auto record = [&](const std::string& data, char section, std::size_t number) {
    std::string line = data;
    line.resize(kDataColumns, ' ');
    out += line + sequence(section, number) + "\n";
  };

  // The Start section is free text for the person opening the file.
  const std::vector<std::string> start{"deflash grinding paths and flash-root surfaces, millimetres:",
                                       "rational B-spline curves (entity 126) and surfaces (entity 128)."};
  for (std::size_t i = 0; i < start.size(); ++i) record(start[i], 'S', i + 1);
  const std::size_t start_lines = start.size();

  const std::vector<std::string> global_values{
      hollerith(","), hollerith(";"), hollerith(model.product), hollerith(model.product),
      hollerith("deflash"), hollerith("deflash pathfit IGES writer 1"),
      "32", "38", "6", "308", "15",  // integer bits, single and double precision range/digits
      hollerith(model.product),
      real(1.0),                     // model space scale
      "2", hollerith("MM"),          // units: millimetres
      "1", real(1.0),                // line weight gradations, maximum line width
      hollerith(timestamp),
      real(1e-6),                    // minimum resolution (mm)
      real(max_coordinate),
      hollerith(model.author), hollerith(model.organization),
      "11",                          // IGES 5.3
      "0",                           // no drafting standard
      hollerith(timestamp)};
  const std::vector<std::string> global = pack(global_values, kDataColumns);
  for (std::size_t i = 0; i < global.size(); ++i) record(global[i], 'G', i + 1);

  // Parameter data first (the directory needs its pointers and line counts), written after the directory.
  std::string directory, parameters;
  std::size_t parameter_line = 1;
  for (std::size_t e = 0; e < entities.size(); ++e) {
    const Entity& entity = entities[e];
    const std::size_t de = 2 * e + 1;
    const std::vector<std::string> lines = pack(entity.parameters, kParameterColumns);
    const auto field = [](const std::string& s) { return right(s, 8); };
    const std::string type = std::to_string(entity.type);
    // Line font 1 (solid) for curves, none for surfaces; status 00000000: visible, independent, geometry.
    directory += field(type) + field(std::to_string(parameter_line)) + field("0") + field(entity.type == 126 ? "1" : "0") +
                 field("0") + field("0") + field("0") + field("0") + "00000000" + sequence('D', de) + "\n";
    directory += field(type) + field("0") + field("0") + field(std::to_string(lines.size())) + field("0") +
                 std::string(16, ' ') + field(entity.label) + field("0") + sequence('D', de + 1) + "\n";
    for (const std::string& l : lines) {
      std::string line = l;
      line.resize(kParameterColumns, ' ');
      parameters += line + " " + right(std::to_string(de), 7) + sequence('P', parameter_line) + "\n";
      ++parameter_line;
    }
  }
  out += directory + parameters;
  const std::string counts = sequence('S', start_lines) + sequence('G', global.size()) +
                             sequence('D', 2 * entities.size()) + sequence('P', parameter_line - 1);
  record(counts, 'T', 1);
  return out;
}

void write_iges(const IgesModel& model, const std::filesystem::path& path) {
  const std::string text = iges_text(model);
  // Same directory, so the rename is atomic; the pid keeps concurrent writers apart.
  std::filesystem::path temporary = path;
  temporary += ".tmp." + std::to_string(::getpid());
  {
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    require(static_cast<bool>(file), "write_iges: cannot create " + temporary.string());
    file.write(text.data(), static_cast<std::streamsize>(text.size()));
    file.close();
    if (!file) {
      std::error_code ignored;
      std::filesystem::remove(temporary, ignored);
      throw Error("write_iges: cannot write " + temporary.string());
    }
  }
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw Error("write_iges: cannot rename " + temporary.string() + " to " + path.string() + ": " + error.message());
  }
}

}  // namespace deflash::pathfit
