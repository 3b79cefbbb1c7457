#include "deflash/io/stl.hpp"

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string_view>
#include <unordered_map>

#include "deflash/core/error.hpp"
#include "deflash/io/file_format.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "file_access.hpp"
#include "scalar_type.hpp"
#include "text.hpp"

namespace deflash::io {
namespace {

constexpr std::size_t kBinaryHeaderBytes = 80;
constexpr std::size_t kBinaryPreambleBytes = 84;  // header + uint32 facet count
constexpr std::size_t kBinaryFacetBytes = 50;     // normal, 3 corners (12 floats), uint16 attribute

bool finite(const Point3f& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// Zero area to float precision: the cross product of the edges is no larger than what rounding the corner
// coordinates to float can produce. Computed in double, where float differences and products are exact
// enough for the comparison to mean what it says.
bool degenerate(const Point3f& a, const Point3f& b, const Point3f& c) {
  const double ab[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
  const double ac[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
  const double bc[3] = {double(c.x) - b.x, double(c.y) - b.y, double(c.z) - b.z};
  const double cross[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  const double twice_area = std::sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]);
  auto length = [](const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
  const double longest_edge = std::max({length(ab), length(ac), length(bc)});
  double largest_coordinate = 0;
  for (const Point3f* p : {&a, &b, &c})
    largest_coordinate = std::max({largest_coordinate, std::fabs(double(p->x)), std::fabs(double(p->y)),
                                   std::fabs(double(p->z))});
  // A triangle of coincident corners at the origin has every factor zero: still degenerate.
  return twice_area <= 4.0 * double(FLT_EPSILON) * std::max(largest_coordinate, longest_edge) * longest_edge;
}

// Collects facets into an indexed mesh: welds equal corners, drops degenerate facets, counts normals that
// contradict the winding.
class MeshBuilder {
 public:
  explicit MeshBuilder(std::size_t expected_facets) {
    mesh_.triangles.reserve(expected_facets);
    // A closed mesh has about half as many vertices as facets.
    mesh_.vertices.reserve(expected_facets / 2 + 3);
    index_of_.reserve(expected_facets / 2 + 3);
  }

  // Corners already checked finite; stored_normal may be anything a writer put there.
  void add_facet(const float stored_normal[3], const Point3f corners[3]) {
    ++stats_.triangles_in_file;
    if (degenerate(corners[0], corners[1], corners[2])) {
      ++stats_.degenerate_dropped;
      return;
    }
    const double ab[3] = {double(corners[1].x) - corners[0].x, double(corners[1].y) - corners[0].y,
                          double(corners[1].z) - corners[0].z};
    const double ac[3] = {double(corners[2].x) - corners[0].x, double(corners[2].y) - corners[0].y,
                          double(corners[2].z) - corners[0].z};
    const double winding[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                               ab[0] * ac[1] - ab[1] * ac[0]};
    const double agreement =
        winding[0] * stored_normal[0] + winding[1] * stored_normal[1] + winding[2] * stored_normal[2];
    if (agreement < 0) ++stats_.normals_disagreeing;  // NaN normals compare false: not counted, not used
    TriangleIndices triangle{};
    for (int k = 0; k < 3; ++k) triangle[static_cast<std::size_t>(k)] = vertex_index(corners[k]);
    mesh_.triangles.push_back(triangle);
  }

  TriangleMesh finish(const std::string& label, const char* format) {
    stats_.format = format;
    if (stats_.triangles_in_file == 0) throw Error(label + ": " + format + " file holds no facets");
    if (mesh_.triangles.empty())
      throw Error(label + ": all " + std::to_string(stats_.triangles_in_file) + " facets are degenerate (zero area)");
    return std::move(mesh_);
  }

  const MeshReadStats& stats() const { return stats_; }

 private:
  struct Key {
    std::uint32_t x, y, z;
    bool operator==(const Key& other) const { return x == other.x && y == other.y && z == other.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = (std::uint64_t(k.x) * 0x9E3779B97F4A7C15ull) ^ (std::uint64_t(k.y) * 0xC2B2AE3D27D4EB4Full) ^
                        (std::uint64_t(k.z) * 0x165667B19E3779F9ull);
      h ^= h >> 29;
      return static_cast<std::size_t>(h);
    }
  };

  static std::uint32_t bits(float value) {
    value += 0.0f;  // -0 becomes +0: equal coordinates must weld whatever their sign bit
    std::uint32_t b = 0;
    std::memcpy(&b, &value, sizeof b);
    return b;
  }

  std::uint32_t vertex_index(const Point3f& p) {
    const auto next = static_cast<std::uint32_t>(mesh_.vertices.size());
    const auto [it, inserted] = index_of_.try_emplace(Key{bits(p.x), bits(p.y), bits(p.z)}, next);
    if (inserted)
      mesh_.vertices.push_back(p);
    else
      ++stats_.corners_welded;
    return it->second;
  }

  TriangleMesh mesh_;
  MeshReadStats stats_;
  std::unordered_map<Key, std::uint32_t, KeyHash> index_of_;
};

float load_float(const unsigned char* p) {
  const std::uint32_t b = detail::load_u32(p, false);
  float value = 0;
  std::memcpy(&value, &b, sizeof value);
  return value;
}

std::uint32_t declared_facets(std::string_view bytes) {
  return detail::load_u32(reinterpret_cast<const unsigned char*>(bytes.data()) + kBinaryHeaderBytes, false);
}

bool binary_size_matches(std::string_view bytes) {
  if (bytes.size() < kBinaryPreambleBytes) return false;
  return bytes.size() == kBinaryPreambleBytes + std::uint64_t(declared_facets(bytes)) * kBinaryFacetBytes;
}

bool starts_with_solid(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  if (bytes.size() - i < 5) return false;
  for (std::size_t k = 0; k < 5; ++k)
    if (std::tolower(static_cast<unsigned char>(bytes[i + k])) != "solid"[k]) return false;
  return i + 5 == bytes.size() || std::isspace(static_cast<unsigned char>(bytes[i + 5]));
}

TriangleMesh parse_binary(std::string_view bytes, const std::string& label, MeshReadStats& stats) {
  const std::uint32_t count = declared_facets(bytes);
  MeshBuilder builder(count);
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data()) + kBinaryPreambleBytes;
  for (std::uint32_t f = 0; f < count; ++f) {
    const unsigned char* facet = data + std::size_t(f) * kBinaryFacetBytes;
    float normal[3];
    for (int k = 0; k < 3; ++k) normal[k] = load_float(facet + 4 * k);
    Point3f corners[3];
    for (int c = 0; c < 3; ++c) {
      const unsigned char* corner = facet + 12 + 12 * c;
      corners[c] = {load_float(corner), load_float(corner + 4), load_float(corner + 8)};
      if (!finite(corners[c]))
        throw Error(label + ": binary STL facet " + std::to_string(f) + " (byte offset " +
                    std::to_string(kBinaryPreambleBytes + std::size_t(f) * kBinaryFacetBytes) + ") corner " +
                    std::to_string(c) + " has a NaN or infinite coordinate");
    }
    builder.add_facet(normal, corners);
  }
  TriangleMesh mesh = builder.finish(label, "binary STL");
  stats = builder.stats();
  return mesh;
}

// Whitespace-separated tokens with the line each one is on.
class Tokens {
 public:
  explicit Tokens(std::string_view text) : text_(text) {}

  bool next(std::string_view& token) {
    while (position_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[position_]))) {
      if (text_[position_] == '\n') ++line_;
      ++position_;
    }
    if (position_ == text_.size()) return false;
    const std::size_t start = position_;
    while (position_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[position_]))) ++position_;
    token = text_.substr(start, position_ - start);
    return true;
  }

  // The solid's name and whatever else follows "solid"/"endsolid" on its line.
  void skip_rest_of_line() {
    while (position_ < text_.size() && text_[position_] != '\n') ++position_;
  }

  std::size_t line() const { return line_; }

 private:
  std::string_view text_;
  std::size_t position_ = 0;
  std::size_t line_ = 1;
};

bool keyword_is(std::string_view token, std::string_view keyword) {
  if (token.size() != keyword.size()) return false;
  for (std::size_t i = 0; i < token.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(token[i])) != keyword[i]) return false;
  return true;
}

class AsciiParser {
 public:
  AsciiParser(std::string_view text, const std::string& label) : tokens_(text), label_(label), builder_(0) {}

  TriangleMesh parse(MeshReadStats& stats) {
    expect("solid", "at the start of the file");
    tokens_.skip_rest_of_line();
    std::string_view token;
    for (;;) {
      if (!tokens_.next(token))
        fail("the file ends without 'endsolid' after " + std::to_string(facets_) + " facets (truncated?)");
      if (keyword_is(token, "facet")) {
        read_facet();
      } else if (keyword_is(token, "endsolid")) {
        tokens_.skip_rest_of_line();
        if (!tokens_.next(token)) break;
        if (!keyword_is(token, "solid")) unexpected(token, "'solid' or the end of the file after 'endsolid'");
        tokens_.skip_rest_of_line();
      } else {
        unexpected(token, "'facet' or 'endsolid'");
      }
    }
    TriangleMesh mesh = builder_.finish(label_, "ASCII STL");
    stats = builder_.stats();
    return mesh;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(label_ + ": ASCII STL line " + std::to_string(tokens_.line()) + ": " + what);
  }
  [[noreturn]] void unexpected(std::string_view token, const std::string& expected) const {
    fail("expected " + expected + ", found '" + detail::excerpt(token) + "'");
  }

  std::string in_facet() const { return " in facet " + std::to_string(facets_); }

  void expect(std::string_view keyword, const std::string& where) {
    std::string_view token;
    if (!tokens_.next(token))
      fail("the file ends where '" + std::string(keyword) + "' was expected " + where + " (truncated?)");
    if (!keyword_is(token, keyword)) unexpected(token, "'" + std::string(keyword) + "' " + where);
  }

  float number(const std::string& what) {
    std::string_view token;
    if (!tokens_.next(token)) fail("the file ends where " + what + " was expected (truncated?)");
    double value = 0;
    if (detail::parse_number(token, detail::ScalarType::Float32, value) != detail::ParsedNumber::Ok)
      fail("expected a number for " + what + ", found '" + detail::excerpt(token) + "'");
    return static_cast<float>(value);
  }

  void read_facet() {
    const std::string where = in_facet();
    expect("normal", "after 'facet'" + where);
    float normal[3];
    static const char* const axis[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) normal[k] = number("the normal's " + std::string(axis[k]) + where);
    expect("outer", "after the facet normal" + where);
    expect("loop", "after 'outer'" + where);
    Point3f corners[3];
    for (int c = 0; c < 3; ++c) {
      const std::string corner = "vertex " + std::to_string(c) + where;
      expect("vertex", c == 0 ? "after 'outer loop'" + where : "as corner " + std::to_string(c) + where);
      float xyz[3];
      for (int k = 0; k < 3; ++k) xyz[k] = number("the " + std::string(axis[k]) + " coordinate of " + corner);
      corners[c] = {xyz[0], xyz[1], xyz[2]};
      if (!finite(corners[c])) fail(corner + " has a NaN or infinite coordinate");
    }
    expect("endloop", "after three vertices" + where + " (STL facets are triangles)");
    expect("endfacet", "after 'endloop'" + where);
    builder_.add_facet(normal, corners);
    ++facets_;
  }

  Tokens tokens_;
  const std::string& label_;
  MeshBuilder builder_;
  std::size_t facets_ = 0;
};

void check_writable(const TriangleMesh& mesh, const std::string& label) {
  require(!mesh.triangles.empty(), label + ": cannot write STL: the mesh has no triangles");
  require(mesh.triangles.size() <= std::numeric_limits<std::uint32_t>::max(),
          label + ": cannot write STL: " + std::to_string(mesh.triangles.size()) +
              " triangles exceed binary STL's 32-bit facet count");
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    require(finite(mesh.vertices[v]),
            label + ": cannot write STL: vertex " + std::to_string(v) + " has a NaN or infinite coordinate");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::uint32_t index : mesh.triangles[t])
      require(index < mesh.vertices.size(), label + ": cannot write STL: triangle " + std::to_string(t) +
                                                " refers to vertex " + std::to_string(index) + " of " +
                                                std::to_string(mesh.vertices.size()));
}

// Unit normal of the winding, in float as STL stores it; zero for a degenerate triangle.
void winding_normal(const Point3f& a, const Point3f& b, const Point3f& c, float out[3]) {
  const double ab[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
  const double ac[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  const double length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int k = 0; k < 3; ++k) out[k] = length > 0 ? static_cast<float>(n[k] / length) : 0.0f;
}

void put_float(std::string& out, float value) {
  std::uint32_t b = 0;
  std::memcpy(&b, &value, sizeof b);
  for (int k = 0; k < 4; ++k) out += static_cast<char>((b >> (8 * k)) & 0xffu);
}

std::string binary_bytes(const TriangleMesh& mesh) {
  std::string out;
  out.reserve(kBinaryPreambleBytes + mesh.triangles.size() * kBinaryFacetBytes);
  // Must not start with "solid": readers that go by the prefix would take the file for ASCII.
  std::string header = "binary STL written by deflash; units: mm";
  header.resize(kBinaryHeaderBytes, ' ');
  out += header;
  const auto count = static_cast<std::uint32_t>(mesh.triangles.size());
  for (int k = 0; k < 4; ++k) out += static_cast<char>((count >> (8 * k)) & 0xffu);
  for (const TriangleIndices& t : mesh.triangles) {
    const Point3f& a = mesh.vertices[t[0]];
    const Point3f& b = mesh.vertices[t[1]];
    const Point3f& c = mesh.vertices[t[2]];
    float normal[3];
    winding_normal(a, b, c, normal);
    for (float value : normal) put_float(out, value);
    for (const Point3f* p : {&a, &b, &c}) {
      put_float(out, p->x);
      put_float(out, p->y);
      put_float(out, p->z);
    }
    out += '\0';
    out += '\0';
  }
  return out;
}

std::string ascii_bytes(const TriangleMesh& mesh) {
  std::string out;
  out.reserve(32 + mesh.triangles.size() * 200);
  out += "solid deflash (units: mm)\n";
  auto put_xyz = [&out](float x, float y, float z) {
    detail::append_float(out, x);
    out += ' ';
    detail::append_float(out, y);
    out += ' ';
    detail::append_float(out, z);
    out += '\n';
  };
  for (const TriangleIndices& t : mesh.triangles) {
    const Point3f& a = mesh.vertices[t[0]];
    const Point3f& b = mesh.vertices[t[1]];
    const Point3f& c = mesh.vertices[t[2]];
    float normal[3];
    winding_normal(a, b, c, normal);
    out += "  facet normal ";
    put_xyz(normal[0], normal[1], normal[2]);
    out += "    outer loop\n";
    for (const Point3f* p : {&a, &b, &c}) {
      out += "      vertex ";
      put_xyz(p->x, p->y, p->z);
    }
    out += "    endloop\n  endfacet\n";
  }
  out += "endsolid deflash\n";
  return out;
}

}  // namespace

TriangleMesh read_stl(const std::filesystem::path& path, MeshReadStats* stats) {
  const std::string label = detail::file_label(path);
  const std::string bytes = detail::read_file_bytes(path);
  MeshReadStats found;
  TriangleMesh mesh;
  if (binary_size_matches(bytes)) {
    mesh = parse_binary(bytes, label, found);
  } else if (starts_with_solid(bytes)) {
    try {
      mesh = AsciiParser(bytes, label).parse(found);
    } catch (const Error& ascii_error) {
      // SolidWorks and others start binary headers with "solid": a broken binary file must not be reported
      // only as bad ASCII.
      if (bytes.size() < kBinaryPreambleBytes) throw;
      const std::uint64_t expected = kBinaryPreambleBytes + std::uint64_t(declared_facets(bytes)) * kBinaryFacetBytes;
      throw Error(std::string(ascii_error.what()) + " (nor is it a binary STL: its header declares " +
                  std::to_string(declared_facets(bytes)) + " facets, " + std::to_string(expected) +
                  " bytes, but the file has " + std::to_string(bytes.size()) + " bytes)");
    }
  } else if (bytes.size() < kBinaryPreambleBytes) {
    throw Error(label + ": not an STL file: " + std::to_string(bytes.size()) +
                " bytes is shorter than a binary STL's 84-byte header and facet count, and it does not start "
                "with 'solid'");
  } else {
    const std::uint32_t count = declared_facets(bytes);
    const std::uint64_t expected = kBinaryPreambleBytes + std::uint64_t(count) * kBinaryFacetBytes;
    const std::uint64_t size = bytes.size();
    if (size < expected)
      throw Error(label + ": binary STL is truncated: its header declares " + std::to_string(count) +
                  " facets, " + std::to_string(expected) + " bytes, but the file has only " + std::to_string(size) +
                  " bytes (" + std::to_string((size - kBinaryPreambleBytes) / kBinaryFacetBytes) + " whole facets)");
    throw Error(label + ": binary STL facet count does not match the file size: its header declares " +
                std::to_string(count) + " facets, " + std::to_string(expected) + " bytes, but the file has " +
                std::to_string(size) + " bytes");
  }
  if (stats) *stats = found;
  return mesh;
}

TriangleMesh read_mesh(const std::filesystem::path& path, MeshReadStats* stats) {
  if (require_format(path, {FileFormat::Stl, FileFormat::Ply}, "mesh") == FileFormat::Stl) return read_stl(path, stats);
  return mesh_from_ply(read_ply(path), path, stats);
}

TriangleMesh mesh_from_ply(ReadResult read, const std::filesystem::path& path, MeshReadStats* stats) {
  const std::string label = detail::file_label(path);
  require(!read.triangles.empty(), label + ": PLY file has no faces, so it is a point cloud, not a mesh (" +
                                       std::to_string(read.cloud.size()) + " vertices and no 'face' element)");
  require(read.non_finite_dropped == 0, label + ": PLY mesh has " + std::to_string(read.non_finite_dropped) +
                                            " vertices with a NaN or infinite coordinate");
  MeshReadStats found;
  found.format = "PLY";
  found.triangles_in_file = read.triangles.size();
  TriangleMesh mesh;
  mesh.vertices = std::move(read.cloud.points);
  mesh.triangles.reserve(read.triangles.size());
  for (const TriangleIndices& t : read.triangles) {
    if (degenerate(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]))
      ++found.degenerate_dropped;
    else
      mesh.triangles.push_back(t);
  }
  require(!mesh.triangles.empty(), label + ": all " + std::to_string(found.triangles_in_file) +
                                       " PLY faces are degenerate (zero area)");
  if (stats) *stats = found;
  return mesh;
}

void write_stl(const TriangleMesh& mesh, const std::filesystem::path& path, StlFormat format) {
  const std::string label = detail::file_label(path);
  check_writable(mesh, label);
  detail::write_file_atomically(path, format == StlFormat::Binary ? binary_bytes(mesh) : ascii_bytes(mesh));
}

}  // namespace deflash::io
