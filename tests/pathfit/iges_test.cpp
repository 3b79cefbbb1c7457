// IGES export read back by an independent minimal parser (fixed columns, free-format parameters,
// Hollerith strings) and evaluated by an independent de Boor evaluator: the curves and surfaces a CAD
// reader rebuilds equal the originals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <unistd.h>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/iges.hpp"

namespace deflash::pathfit {
namespace {

// ---- minimal IGES reader --------------------------------------------------------------------------

struct Record {
  std::string data;  // columns 1-72
  char section;      // column 73
  int number;        // columns 74-80
};

// Free-format values: comma-separated, ';' ends the list; "nH..." is a string of exactly n characters.
std::vector<std::string> parse_values(const std::string& text) {
  std::vector<std::string> values;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && text[i] == ' ') ++i;
    std::size_t j = i;
    while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) ++j;
    std::string value;
    if (j > i && j < text.size() && text[j] == 'H') {
      const std::size_t n = std::stoul(text.substr(i, j - i));
      value = text.substr(j + 1, n);
      i = j + 1 + n;
      while (i < text.size() && text[i] == ' ') ++i;
    } else {
      j = text.find_first_of(",;", i);
      if (j == std::string::npos) j = text.size();
      value = text.substr(i, j - i);
      while (!value.empty() && value.back() == ' ') value.pop_back();
      i = j;
    }
    values.push_back(value);
    if (i >= text.size() || text[i] == ';') break;
    ++i;  // the comma
  }
  return values;
}

double real(const std::string& s) {
  std::string t = s;
  for (char& c : t)
    if (c == 'D') c = 'E';
  return std::strtod(t.c_str(), nullptr);
}
int integer(const std::string& s) { return std::stoi(s); }

struct DirectoryEntry {
  int type = 0, parameter_start = 0, parameter_lines = 0, form = 0;
  std::string label;
  int sequence = 0;
};

struct Parsed {
  std::map<char, std::vector<Record>> sections;
  std::vector<std::string> global;
  std::vector<DirectoryEntry> entities;
  std::vector<std::vector<std::string>> parameters;  // per entity
  std::vector<int> back_pointers_ok;                 // per entity: all P lines point back to its DE
};

std::string trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(' ');
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(' ') - a + 1);
}

Parsed parse(const std::string& text) {
  Parsed out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    EXPECT_EQ(line.size(), 80u) << "'" << line << "'";
    if (line.size() != 80) continue;
    out.sections[line[72]].push_back({line.substr(0, 72), line[72], std::stoi(line.substr(73, 7))});
  }
  for (const auto& [letter, records] : out.sections)
    for (std::size_t i = 0; i < records.size(); ++i) EXPECT_EQ(records[i].number, static_cast<int>(i + 1)) << letter;
  std::string global;
  for (const Record& r : out.sections['G']) global += r.data;
  out.global = parse_values(global);
  const auto& de = out.sections['D'];
  EXPECT_EQ(de.size() % 2, 0u);
  for (std::size_t i = 0; i + 1 < de.size(); i += 2) {
    auto field = [](const Record& r, int k) { return trim(r.data.substr(static_cast<std::size_t>(8 * (k - 1)), 8)); };
    DirectoryEntry e;
    e.type = integer(field(de[i], 1));
    e.parameter_start = integer(field(de[i], 2));
    EXPECT_EQ(integer(field(de[i + 1], 1)), e.type);
    e.parameter_lines = integer(field(de[i + 1], 4));
    e.form = integer(field(de[i + 1], 5));
    e.label = field(de[i + 1], 8);
    e.sequence = de[i].number;
    out.entities.push_back(e);
    std::string data;
    bool back = true;
    const auto& P = out.sections['P'];
    for (int k = 0; k < e.parameter_lines; ++k) {
      const Record& r = P.at(static_cast<std::size_t>(e.parameter_start - 1 + k));
      data += r.data.substr(0, 64);
      back = back && integer(trim(r.data.substr(65, 7))) == e.sequence;
    }
    out.parameters.push_back(parse_values(data));
    out.back_pointers_ok.push_back(back);
  }
  return out;
}

// ---- independent evaluation -----------------------------------------------------------------------

// de Boor on homogeneous 4D points: value of sum N_i(t) D_i on [T[p], T[n+1]] for knot vector T.
Eigen::Vector4d de_boor(const std::vector<double>& T, int p, const std::vector<Eigen::Vector4d>& D, double t) {
  const std::size_t n = D.size() - 1;
  std::size_t k = static_cast<std::size_t>(p);
  while (k < n && T[k + 1] <= t) ++k;
  std::vector<Eigen::Vector4d> d;
  for (int j = 0; j <= p; ++j) d.push_back(D[k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j)]);
  for (int r = 1; r <= p; ++r)
    for (int j = p; j >= r; --j) {
      const std::size_t i = k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j);
      const double a = (t - T[i]) / (T[i + static_cast<std::size_t>(p - r) + 1] - T[i]);
      d[static_cast<std::size_t>(j)] = (1 - a) * d[static_cast<std::size_t>(j - 1)] + a * d[static_cast<std::size_t>(j)];
    }
  return d[static_cast<std::size_t>(p)];
}

struct ParsedCurve {
  int K, M, prop[4];
  std::vector<double> T, W;
  std::vector<Eigen::Vector3d> P;
  double V0, V1;
  Eigen::Vector3d normal;
  Eigen::Vector3d at(double t) const {
    std::vector<Eigen::Vector4d> D;
    for (std::size_t i = 0; i < P.size(); ++i) D.emplace_back(W[i] * P[i].x(), W[i] * P[i].y(), W[i] * P[i].z(), W[i]);
    const Eigen::Vector4d h = de_boor(T, M, D, t);
    return h.head<3>() / h.w();
  }
};

ParsedCurve curve_126(const std::vector<std::string>& v) {
  ParsedCurve c;
  EXPECT_EQ(v.at(0), "126");
  c.K = integer(v.at(1));
  c.M = integer(v.at(2));
  for (int i = 0; i < 4; ++i) c.prop[i] = integer(v.at(static_cast<std::size_t>(3 + i)));
  std::size_t at = 7;
  const std::size_t knots = static_cast<std::size_t>(c.K + c.M + 2), count = static_cast<std::size_t>(c.K + 1);
  for (std::size_t i = 0; i < knots; ++i) c.T.push_back(real(v.at(at++)));
  for (std::size_t i = 0; i < count; ++i) c.W.push_back(real(v.at(at++)));
  for (std::size_t i = 0; i < count; ++i, at += 3) c.P.emplace_back(real(v.at(at)), real(v.at(at + 1)), real(v.at(at + 2)));
  c.V0 = real(v.at(at++));
  c.V1 = real(v.at(at++));
  c.normal = Eigen::Vector3d(real(v.at(at)), real(v.at(at + 1)), real(v.at(at + 2)));
  EXPECT_EQ(v.size(), at + 3);
  return c;
}

struct ParsedSurface {
  int K1, K2, M1, M2, prop[5];
  std::vector<double> S, T, W;
  std::vector<Eigen::Vector3d> P;
  double U0, U1, V0, V1;
  // Tensor product: de Boor along u for every row j, then along v.
  Eigen::Vector3d at(double u, double v) const {
    std::vector<Eigen::Vector4d> column;
    for (int j = 0; j <= K2; ++j) {
      std::vector<Eigen::Vector4d> row;
      for (int i = 0; i <= K1; ++i) {
        const std::size_t k = static_cast<std::size_t>(i + (K1 + 1) * j);
        row.emplace_back(W[k] * P[k].x(), W[k] * P[k].y(), W[k] * P[k].z(), W[k]);
      }
      column.push_back(de_boor(S, M1, row, u));
    }
    const Eigen::Vector4d h = de_boor(T, M2, column, v);
    return h.head<3>() / h.w();
  }
};

ParsedSurface surface_128(const std::vector<std::string>& v) {
  ParsedSurface s;
  EXPECT_EQ(v.at(0), "128");
  s.K1 = integer(v.at(1));
  s.K2 = integer(v.at(2));
  s.M1 = integer(v.at(3));
  s.M2 = integer(v.at(4));
  for (int i = 0; i < 5; ++i) s.prop[i] = integer(v.at(static_cast<std::size_t>(5 + i)));
  std::size_t at = 10;
  for (int i = 0; i < s.K1 + s.M1 + 2; ++i) s.S.push_back(real(v.at(at++)));
  for (int i = 0; i < s.K2 + s.M2 + 2; ++i) s.T.push_back(real(v.at(at++)));
  const std::size_t count = static_cast<std::size_t>((s.K1 + 1) * (s.K2 + 1));
  for (std::size_t i = 0; i < count; ++i) s.W.push_back(real(v.at(at++)));
  for (std::size_t i = 0; i < count; ++i, at += 3) s.P.emplace_back(real(v.at(at)), real(v.at(at + 1)), real(v.at(at + 2)));
  s.U0 = real(v.at(at++));
  s.U1 = real(v.at(at++));
  s.V0 = real(v.at(at++));
  s.V1 = real(v.at(at++));
  EXPECT_EQ(v.size(), at);
  return s;
}

// ---- the model --------------------------------------------------------------------------------------

Nurbs open_curve() {
  std::vector<Eigen::Vector3d> q;
  for (int i = 0; i < 80; ++i) {
    const double s = i / 79.0 * 4;
    q.emplace_back(123.4 + 40 * std::cos(s), -56.7 + 25 * std::sin(s), 3 * s * s);
  }
  return approximate(q, 15);
}

Nurbs closed_curve() {  // planar (z = 12.5) periodic loop
  std::vector<Eigen::Vector3d> q;
  for (int i = 0; i < 36; ++i) {
    const double a = 2 * M_PI * i / 36.0;
    q.emplace_back(50 * std::cos(a) + 6 * std::cos(3 * a), 30 * std::sin(a), 12.5);
  }
  return interpolate_cubic(q, true);
}

Nurbs quarter_circle() {  // rational: the exact quarter of the unit circle scaled to 20 mm
  Nurbs c;
  c.degree = 2;
  c.knots = {0, 0, 0, 1, 1, 1};
  c.control_points = {{20, 0, 0}, {20, 20, 0}, {0, 20, 0}};
  c.weights = {1, std::sqrt(0.5), 1};
  return c;
}

BsplineSurface surface() {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 40; ++j) {
      const double u = i / 60.0, v = j / 40.0, x = 60 * u, y = 40 * v;
      uv.emplace_back(u, v);
      points.emplace_back(x, y, 0.01 * x * x + 0.005 * x * y + 2 * std::sin(x / 15) * std::cos(y / 12));
    }
  SurfaceFitOptions options;
  options.control_points_u = 10;
  options.control_points_v = 7;
  return fit_surface(points, uv, options).surface;
}

IgesModel model() {
  IgesModel m;
  m.curves = {{"PATH_OPEN_0001", open_curve()}, {"LOOP", closed_curve()}, {"ARC", quarter_circle()}};
  m.surfaces = {{"FLASHROOT", surface()}};
  m.product = "casting 4711, side A: flash root and grinding paths";  // long enough to wrap in the G section
  m.author = "deflash test";
  m.organization = "QA";
  m.timestamp_utc = "20240131.235959";
  return m;
}

// ---- tests ------------------------------------------------------------------------------------------

TEST(Iges, SectionsRecordsAndGlobalParameters) {
  const IgesModel m = model();
  const std::string text = iges_text(m);
  const Parsed p = parse(text);
  ASSERT_EQ(p.sections.count('S'), 1u);
  EXPECT_NE(trim(p.sections.at('S').back().data).back(), ' ');  // free text, not cut mid-word
  for (const Record& r : p.sections.at('S')) EXPECT_LT(trim(r.data).size(), 72u);
  ASSERT_EQ(p.sections.at('T').size(), 1u);
  // Terminate record: S, G, D, P counts.
  const std::string t = p.sections.at('T')[0].data;
  EXPECT_EQ(t.substr(0, 8), "S" + std::string(6, '0') + std::to_string(p.sections.at('S').size()));
  EXPECT_EQ(integer(t.substr(9, 7)), static_cast<int>(p.sections.at('G').size()));
  EXPECT_EQ(t[8], 'G');
  EXPECT_EQ(t[16], 'D');
  EXPECT_EQ(integer(t.substr(17, 7)), static_cast<int>(p.sections.at('D').size()));
  EXPECT_EQ(t[24], 'P');
  EXPECT_EQ(integer(t.substr(25, 7)), static_cast<int>(p.sections.at('P').size()));
  // Section order S, G, D, P, T.
  std::string order;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (order.empty() || order.back() != line[72]) order += line[72];
  EXPECT_EQ(order, "SGDPT");

  ASSERT_GE(p.global.size(), 25u);
  EXPECT_EQ(p.global[0], ",");
  EXPECT_EQ(p.global[1], ";");
  EXPECT_EQ(p.global[2], m.product);  // wrapped over two G records and joined back
  EXPECT_EQ(integer(p.global[13]), 2);
  EXPECT_EQ(p.global[14], "MM");
  EXPECT_EQ(p.global[17], m.timestamp_utc);
  EXPECT_EQ(p.global[20], m.author);
  EXPECT_EQ(p.global[21], m.organization);
  EXPECT_EQ(integer(p.global[22]), 11);
  EXPECT_GT(real(p.global[19]), 100.0);  // max coordinate

  ASSERT_EQ(p.entities.size(), 4u);
  EXPECT_EQ(p.entities[0].type, 126);
  EXPECT_EQ(p.entities[0].label, "PATH_OPE");  // 8 characters
  EXPECT_EQ(p.entities[1].label, "LOOP");
  EXPECT_EQ(p.entities[3].type, 128);
  EXPECT_EQ(p.entities[3].label, "FLASHROO");
  for (std::size_t i = 0; i < p.entities.size(); ++i) {
    EXPECT_TRUE(p.back_pointers_ok[i]) << i;
    EXPECT_EQ(p.entities[i].form, 0);
    EXPECT_EQ(p.entities[i].sequence, static_cast<int>(2 * i + 1));
  }
}

TEST(Iges, CurvesReadBackEvaluateLikeTheOriginals) {
  const IgesModel m = model();
  const Parsed p = parse(iges_text(m));
  for (std::size_t e = 0; e < m.curves.size(); ++e) {
    const Nurbs& original = m.curves[e].second;
    const ParsedCurve c = curve_126(p.parameters.at(e));
    EXPECT_EQ(c.K + 1, static_cast<int>(original.control_points.size()));
    EXPECT_EQ(c.M, original.degree);
    EXPECT_EQ(c.V0, original.domain_begin);
    EXPECT_EQ(c.V1, original.domain_end);
    for (int i = 0; i <= 1000; ++i) {
      const double t = c.V0 + (c.V1 - c.V0) * i / 1000.0;
      EXPECT_LT((c.at(t) - original.evaluate(t)).norm(), 1e-6) << e << " " << t;
    }
  }
  // Flags: planar, closed, polynomial, periodic.
  const ParsedCurve open = curve_126(p.parameters[0]), loop = curve_126(p.parameters[1]), arc = curve_126(p.parameters[2]);
  EXPECT_EQ(std::vector<int>(open.prop, open.prop + 4), (std::vector<int>{0, 0, 1, 0}));
  EXPECT_EQ(std::vector<int>(loop.prop, loop.prop + 4), (std::vector<int>{1, 1, 1, 1}));
  EXPECT_EQ(std::vector<int>(arc.prop, arc.prop + 4), (std::vector<int>{1, 0, 0, 0}));
  EXPECT_NEAR(std::abs(loop.normal.z()), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(arc.normal.z()), 1.0, 1e-12);
  // The closed loop as a reader sees it: starts and ends at the same point, and the rational arc is circular.
  EXPECT_LT((loop.at(loop.V0) - loop.at(loop.V1 - 1e-12)).norm(), 1e-6);
  for (int i = 0; i <= 50; ++i) EXPECT_NEAR(arc.at(i / 50.0).norm(), 20.0, 1e-9);
}

TEST(Iges, SurfaceReadsBackEvaluatingLikeTheOriginal) {
  const IgesModel m = model();
  const Parsed p = parse(iges_text(m));
  const BsplineSurface& original = m.surfaces[0].second;
  const ParsedSurface s = surface_128(p.parameters.at(3));
  EXPECT_EQ(s.K1 + 1, original.count_u);
  EXPECT_EQ(s.K2 + 1, original.count_v);
  EXPECT_EQ(s.M1, 3);
  EXPECT_EQ(s.M2, 3);
  EXPECT_EQ(std::vector<int>(s.prop, s.prop + 5), (std::vector<int>{0, 0, 1, 0, 0}));
  EXPECT_EQ(s.U0, 0.0);
  EXPECT_EQ(s.U1, 1.0);
  EXPECT_EQ(s.V0, 0.0);
  EXPECT_EQ(s.V1, 1.0);
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) {
      const double u = i / 40.0, v = j / 40.0;
      EXPECT_LT((s.at(u, v) - original.evaluate(u, v)).norm(), 1e-6) << u << " " << v;
    }
}

TEST(Iges, RationalSurfaceIsFlaggedRational) {
  IgesModel m = model();
  m.curves.clear();
  m.surfaces[0].second.weights[7] = 2.0;
  const Parsed p = parse(iges_text(m));
  const ParsedSurface s = surface_128(p.parameters.at(0));
  EXPECT_EQ(s.prop[2], 0);
  for (int i = 0; i <= 20; ++i)
    EXPECT_LT((s.at(i / 20.0, 0.3) - m.surfaces[0].second.evaluate(i / 20.0, 0.3)).norm(), 1e-6);
}

TEST(Iges, ByteIdenticalAndWrittenAtomically) {
  const IgesModel m = model();
  const std::string a = iges_text(m), b = iges_text(m);
  EXPECT_EQ(a, b);
  const auto dir = std::filesystem::temp_directory_path() / ("deflash_iges_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "paths.igs";
  write_iges(m, path);
  std::ifstream in(path, std::ios::binary);
  std::stringstream content;
  content << in.rdbuf();
  EXPECT_EQ(content.str(), a);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);  // no temporary left behind
  try {
    write_iges(m, dir / "missing" / "x.igs");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
  // Without a timestamp: now, in the documented form.
  IgesModel now = m;
  now.timestamp_utc.clear();
  const std::string ts = parse(iges_text(now)).global.at(17);
  ASSERT_EQ(ts.size(), 15u);
  EXPECT_EQ(ts[8], '.');
}

TEST(Iges, Errors) {
  IgesModel m = model();
  m.curves[1].second.knots[4] = -10;  // decreasing knots
  EXPECT_THROW(iges_text(m), Error);
  m = model();
  m.surfaces[0].second.weights.pop_back();
  EXPECT_THROW(iges_text(m), Error);
  m = model();
  m.timestamp_utc = "2024-01-31";
  EXPECT_THROW(iges_text(m), Error);
  m = model();
  m.author = "tab\there";
  EXPECT_THROW(iges_text(m), Error);
  m = model();
  m.curves[0].first = "bad\nlabel";
  EXPECT_THROW(iges_text(m), Error);
}

}  // namespace
}  // namespace deflash::pathfit
