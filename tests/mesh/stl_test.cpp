// STL reading and writing, and read_mesh's choice of format.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "deflash/io/stl.hpp"
#include "mesh_test_support.hpp"
#include "scratch_dir.hpp"

namespace deflash::mesh::test {
namespace {

using deflash::testing::ScratchDir;

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((v >> (8 * k)) & 0xffu);
}
void put_f32(std::string& out, float f) {
  std::uint32_t v = 0;
  std::memcpy(&v, &f, 4);
  put_u32(out, v);
}

struct Facet {
  float normal[3];
  Point3f corners[3];
};

// A binary STL spelled out: `header` padded to 80 bytes, then the facets.
std::string binary_stl(const std::vector<Facet>& facets, std::string header = "test") {
  header.resize(80, '\0');
  std::string out = header;
  put_u32(out, static_cast<std::uint32_t>(facets.size()));
  for (const Facet& f : facets) {
    for (float n : f.normal) put_f32(out, n);
    for (const Point3f& c : f.corners) {
      put_f32(out, c.x);
      put_f32(out, c.y);
      put_f32(out, c.z);
    }
    out += std::string(2, '\0');
  }
  return out;
}

// The facets of a mesh as an STL writer produces them (normal from the winding).
std::vector<Facet> facets_of(const TriangleMesh& mesh) {
  std::vector<Facet> facets;
  for (const auto& t : mesh.triangles) {
    Facet f{};
    for (int k = 0; k < 3; ++k) f.corners[k] = mesh.vertices[t[static_cast<std::size_t>(k)]];
    const Eigen::Vector3d n =
        (vec(f.corners[1]) - vec(f.corners[0])).cross(vec(f.corners[2]) - vec(f.corners[0])).normalized();
    for (int k = 0; k < 3; ++k) f.normal[k] = static_cast<float>(n[k]);
    facets.push_back(f);
  }
  return facets;
}

const char* const kAsciiCube = R"(solid cube exported by some CAD
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 1 0
 endloop
endfacet
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 1 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 0 0 1
  vertex 1 0 1
  vertex 1 1 1
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 0 0 1
  vertex 1 1 1
  vertex 0 1 1
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 1 0 1
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 1
  vertex 0 0 1
 endloop
endfacet
facet normal 0 1 0
 outer loop
  vertex 0 1 0
  vertex 0 1 1
  vertex 1 1 1
 endloop
endfacet
facet normal 0 1 0
 outer loop
  vertex 0 1 0
  vertex 1 1 1
  vertex 1 1 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 1 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 0 0
 outer loop
  vertex 1 0 0
  vertex 1 1 0
  vertex 1 1 1
 endloop
endfacet
facet normal 1 0 0
 outer loop
  vertex 1 0 0
  vertex 1 1 1
  vertex 1 0 1
 endloop
endfacet
endsolid cube
)";

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no deflash::Error thrown";
  return "";
}

// Same triangles with the same corners in the same order (vertex numbering may differ).
void expect_same_geometry(const TriangleMesh& expected, const TriangleMesh& actual) {
  ASSERT_EQ(expected.triangles.size(), actual.triangles.size());
  for (std::size_t t = 0; t < expected.triangles.size(); ++t)
    for (std::size_t k = 0; k < 3; ++k) {
      const Point3f& a = expected.vertices[expected.triangles[t][k]];
      const Point3f& b = actual.vertices[actual.triangles[t][k]];
      ASSERT_TRUE(a == b) << "triangle " << t << " corner " << k;
    }
}

TEST(Stl, AsciiCubeWeldsToEightVertices) {
  ScratchDir dir;
  write_bytes(dir.file("cube.stl"), kAsciiCube);
  io::MeshReadStats stats;
  const TriangleMesh mesh = io::read_stl(dir.file("cube.stl"), &stats);
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(stats.format, "ASCII STL");
  EXPECT_EQ(stats.triangles_in_file, 12u);
  EXPECT_EQ(stats.corners_welded, 36u - 8u);
  EXPECT_EQ(stats.degenerate_dropped, 0u);
  EXPECT_EQ(stats.normals_disagreeing, 0u);
  // Welding keeps the connectivity: every edge of a closed mesh is used by exactly two triangles.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (const auto& t : mesh.triangles)
    for (std::size_t k = 0; k < 3; ++k) ++uses[std::minmax(t[k], t[(k + 1) % 3])];
  EXPECT_EQ(uses.size(), 18u);
  for (const auto& [edge, n] : uses) EXPECT_EQ(n, 2);
  // The winding is outward: the normals point away from the centre.
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = vec(mesh.vertices[t[0]]), b = vec(mesh.vertices[t[1]]), c = vec(mesh.vertices[t[2]]);
    EXPECT_GT((b - a).cross(c - a).dot((a + b + c) / 3 - Eigen::Vector3d(0.5, 0.5, 0.5)), 0);
  }
}

TEST(Stl, BinaryCubeWeldsToEightVerticesAndMatchesAscii) {
  ScratchDir dir;
  write_bytes(dir.file("cube.stl"), kAsciiCube);
  const TriangleMesh ascii = io::read_stl(dir.file("cube.stl"));
  write_bytes(dir.file("binary.stl"), binary_stl(facets_of(ascii)));
  io::MeshReadStats stats;
  const TriangleMesh binary = io::read_stl(dir.file("binary.stl"), &stats);
  EXPECT_EQ(stats.format, "binary STL");
  EXPECT_EQ(binary.vertices.size(), 8u);
  expect_same_geometry(ascii, binary);
}

TEST(Stl, BinaryAndAsciiRoundTripsAreExact) {
  ScratchDir dir;
  TriangleMesh sphere = icosphere(37.3, 3);
  // Coordinates that need all of a float's digits.
  for (auto& v : sphere.vertices) v = {v.x + 123.456789f, v.y - 0.000123f, v.z * 1.0000001f};
  for (io::StlFormat format : {io::StlFormat::Binary, io::StlFormat::Ascii}) {
    const auto path = dir.file(format == io::StlFormat::Binary ? "b.stl" : "a.stl");
    io::write_stl(sphere, path, format);
    io::MeshReadStats stats;
    const TriangleMesh back = io::read_stl(path, &stats);
    EXPECT_EQ(stats.format, format == io::StlFormat::Binary ? "binary STL" : "ASCII STL");
    EXPECT_EQ(back.vertices.size(), sphere.vertices.size());
    EXPECT_EQ(stats.normals_disagreeing, 0u);
    expect_same_geometry(sphere, back);
  }
  EXPECT_NE(read_bytes(dir.file("b.stl")).rfind("solid", 0), 0u) << "a binary header must not start with 'solid'";
  EXPECT_EQ(read_bytes(dir.file("b.stl")).size(), 84u + 50u * sphere.triangles.size());
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.stl", "b.stl"})) << "temporary files left behind";
}

TEST(Stl, BinaryWhoseHeaderStartsWithSolidIsReadAsBinary) {
  ScratchDir dir;
  write_bytes(dir.file("cube.stl"), kAsciiCube);
  const TriangleMesh cube = io::read_stl(dir.file("cube.stl"));
  write_bytes(dir.file("sw.stl"), binary_stl(facets_of(cube), "solid PART-42 exported binary"));
  io::MeshReadStats stats;
  const TriangleMesh mesh = io::read_stl(dir.file("sw.stl"), &stats);
  EXPECT_EQ(stats.format, "binary STL");
  expect_same_geometry(cube, mesh);
}

TEST(Stl, NegativeZeroWeldsWithPositiveZero) {
  ScratchDir dir;
  const float n0 = -0.0f;
  std::vector<Facet> facets = {{{0, 0, 1}, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},
                               {{0, 0, 1}, {{1, 0, 0}, {1, 1, 0}, {n0, 1, n0}}}};
  write_bytes(dir.file("z.stl"), binary_stl(facets));
  const TriangleMesh mesh = io::read_stl(dir.file("z.stl"));
  EXPECT_EQ(mesh.vertices.size(), 4u);
}

TEST(Stl, DegenerateFacetsAreDroppedAndCounted) {
  ScratchDir dir;
  std::vector<Facet> facets = {
      {{0, 0, 1}, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},        // fine
      {{0, 0, 1}, {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}}},        // repeated corner
      {{0, 0, 0}, {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}},        // collinear
      {{0, 0, 0}, {{5, 5, 5}, {5, 5, 5}, {5, 5, 5}}},        // a point
      {{0, 0, 1}, {{100, 100, 0}, {101, 100, 0}, {100, 101, 0}}},  // fine
  };
  write_bytes(dir.file("d.stl"), binary_stl(facets));
  io::MeshReadStats stats;
  const TriangleMesh mesh = io::read_stl(dir.file("d.stl"), &stats);
  EXPECT_EQ(stats.triangles_in_file, 5u);
  EXPECT_EQ(stats.degenerate_dropped, 3u);
  ASSERT_EQ(mesh.triangles.size(), 2u);
  EXPECT_TRUE(mesh.vertices[mesh.triangles[1][0]] == (Point3f{100, 100, 0}));
  // A small but real triangle far from the origin is kept.
  facets = {{{0, 0, 1}, {{500, 500, 500}, {500.01f, 500, 500}, {500, 500.01f, 500}}}};
  write_bytes(dir.file("small.stl"), binary_stl(facets));
  EXPECT_EQ(io::read_stl(dir.file("small.stl")).triangles.size(), 1u);
  // All degenerate: an error, not an empty mesh.
  facets = {{{0, 0, 0}, {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}}}};
  write_bytes(dir.file("all.stl"), binary_stl(facets));
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(dir.file("all.stl")); }), "degenerate"));
}

TEST(Stl, WindingIsKeptWhenStoredNormalsDisagree) {
  ScratchDir dir;
  std::vector<Facet> facets = {{{0, 0, -1}, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},   // normal flipped
                               {{0, 0, 0}, {{1, 0, 0}, {1, 1, 0}, {0, 1, 0}}},    // normal missing
                               {{0, 0, 1}, {{0, 0, 0}, {0, 1, 0}, {-1, 0, 0}}}};  // agrees
  const float nan = std::numeric_limits<float>::quiet_NaN();
  facets.push_back({{nan, nan, nan}, {{5, 0, 0}, {6, 0, 0}, {5, 1, 0}}});  // unusable normal: ignored
  write_bytes(dir.file("n.stl"), binary_stl(facets));
  io::MeshReadStats stats;
  const TriangleMesh mesh = io::read_stl(dir.file("n.stl"), &stats);
  EXPECT_EQ(stats.normals_disagreeing, 1u);
  ASSERT_EQ(mesh.triangles.size(), 4u);
  for (std::size_t t = 0; t < facets.size(); ++t)
    for (std::size_t k = 0; k < 3; ++k) EXPECT_TRUE(mesh.vertices[mesh.triangles[t][k]] == facets[t].corners[k]);
}

TEST(Stl, AsciiVariantsAreAccepted) {
  ScratchDir dir;
  // Upper-case keywords, CRLF, no solid name, tabs, '+' signs and exponents, two solids in one file.
  const std::string text =
      "SOLID\r\n FACET NORMAL 0 0 1\r\n  OUTER LOOP\r\n\tVERTEX 0 0 0\r\n\tVERTEX +1.0e0 0 0\r\n"
      "\tVERTEX 0 1E0 -0\r\n  ENDLOOP\r\n ENDFACET\r\nENDSOLID\r\n"
      "solid second\nfacet normal 0 0 1 outer loop vertex 2 0 0 vertex 3 0 0 vertex 2 1 0 endloop endfacet\n"
      "endsolid second";
  write_bytes(dir.file("v.stl"), text);
  const TriangleMesh mesh = io::read_stl(dir.file("v.stl"));
  ASSERT_EQ(mesh.triangles.size(), 2u);
  EXPECT_EQ(mesh.vertices.size(), 6u);
  EXPECT_TRUE(mesh.vertices[mesh.triangles[0][1]] == (Point3f{1, 0, 0}));
}

TEST(Stl, BrokenBinaryFilesAreErrorsNamingTheProblem) {
  ScratchDir dir;
  const std::string good = binary_stl(facets_of(cube()));
  const auto path = dir.file("t.stl");

  write_bytes(path, good.substr(0, good.size() - 7));
  std::string message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, path.string()));
  EXPECT_TRUE(contains(message, "truncated"));
  EXPECT_TRUE(contains(message, "declares 12 facets"));

  write_bytes(path, good + "xyz");
  message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, "does not match the file size"));

  write_bytes(path, good.substr(0, 50));
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "shorter than a binary STL's 84-byte header"));

  write_bytes(path, "");
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "not an STL file"));

  write_bytes(path, binary_stl({}));
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "no facets"));

  // Truncated binary with a header starting with "solid": both readings are reported.
  const std::string solid_header = binary_stl(facets_of(cube()), "solid part");
  write_bytes(path, solid_header.substr(0, solid_header.size() - 50));
  message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, "ASCII STL line"));
  EXPECT_TRUE(contains(message, "nor is it a binary STL"));

  const float nan = std::numeric_limits<float>::quiet_NaN();
  write_bytes(path, binary_stl({{{0, 0, 1}, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},
                                {{0, 0, 1}, {{0, 0, 0}, {1, nan, 0}, {0, 1, 0}}}}));
  message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, "facet 1"));
  EXPECT_TRUE(contains(message, "NaN"));

  EXPECT_TRUE(contains(error_of([&] { io::read_stl(dir.file("missing.stl")); }), "cannot open"));
}

TEST(Stl, BrokenAsciiFilesAreErrorsWithLineNumbers) {
  ScratchDir dir;
  const auto path = dir.file("a.stl");
  const std::string cube_text = kAsciiCube;

  std::string text = cube_text;
  text.replace(text.find("vertex 1 1 0"), 12, "vertex 1 x1 0");  // line 5
  write_bytes(path, text);
  std::string message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, path.string()));
  EXPECT_TRUE(contains(message, "line 6"));
  EXPECT_TRUE(contains(message, "'x1'"));

  write_bytes(path, cube_text.substr(0, cube_text.find("endsolid")));
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "without 'endsolid'"));

  write_bytes(path, cube_text.substr(0, cube_text.find("endloop", 500)));
  message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, "truncated"));

  text = cube_text;
  text.replace(text.find("endloop"), 7, "vertex 2 2 2\n endloop");
  write_bytes(path, text);
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "STL facets are triangles"));

  text = cube_text;
  text.replace(text.find("vertex 0 1 0"), 12, "vertex 0 nan 0");
  write_bytes(path, text);
  message = error_of([&] { io::read_stl(path); });
  EXPECT_TRUE(contains(message, "line 5"));
  EXPECT_TRUE(contains(message, "NaN"));

  write_bytes(path, "solid x\nfacet normal 0 0 1\nouter lop\n");
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "line 3: expected 'loop'"));

  write_bytes(path, "solid x\nendsolid x\n");
  EXPECT_TRUE(contains(error_of([&] { io::read_stl(path); }), "no facets"));
}

TEST(ReadMesh, ChoosesTheReaderByExtension) {
  ScratchDir dir;
  const TriangleMesh sphere = icosphere(10, 2);
  io::write_stl(sphere, dir.file("s.STL"));
  expect_same_geometry(sphere, io::read_mesh(dir.file("s.STL")));

  PointCloud cloud;
  cloud.points = sphere.vertices;
  io::write_ply(cloud, sphere.triangles, dir.file("s.ply"));
  io::MeshReadStats stats;
  const TriangleMesh from_ply = io::read_mesh(dir.file("s.ply"), &stats);
  EXPECT_EQ(stats.format, "PLY");
  EXPECT_EQ(from_ply.vertices.size(), sphere.vertices.size());
  EXPECT_EQ(from_ply.triangles, sphere.triangles);

  // A degenerate PLY face is dropped and counted as for STL.
  std::vector<TriangleIndices> with_degenerate = sphere.triangles;
  with_degenerate.push_back({0, 0, 1});
  io::write_ply(cloud, with_degenerate, dir.file("d.ply"));
  EXPECT_EQ(io::read_mesh(dir.file("d.ply"), &stats).triangles.size(), sphere.triangles.size());
  EXPECT_EQ(stats.degenerate_dropped, 1u);

  io::write_ply(cloud, dir.file("points.ply"));
  EXPECT_TRUE(contains(error_of([&] { io::read_mesh(dir.file("points.ply")); }), "has no faces"));
  EXPECT_TRUE(contains(error_of([&] { io::read_mesh(dir.file("s.obj")); }), "expected .stl or .ply"));
  EXPECT_TRUE(contains(error_of([&] { io::read_mesh(dir.file("noext")); }), "no file extension"));
}

TEST(WriteStl, RefusesInvalidMeshesAndLeavesNoFile) {
  ScratchDir dir;
  TriangleMesh mesh = cube();
  mesh.triangles[3][1] = 8;
  EXPECT_TRUE(contains(error_of([&] { io::write_stl(mesh, dir.file("bad.stl")); }), "refers to vertex 8"));
  mesh = cube();
  mesh.vertices[2].y = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(contains(error_of([&] { io::write_stl(mesh, dir.file("bad.stl")); }), "vertex 2"));
  EXPECT_TRUE(contains(error_of([&] { io::write_stl(TriangleMesh{}, dir.file("bad.stl")); }), "no triangles"));
  EXPECT_TRUE(dir.entries().empty());
  // A failed write leaves the previous file untouched.
  io::write_stl(cube(), dir.file("keep.stl"));
  const std::string before = read_bytes(dir.file("keep.stl"));
  EXPECT_THROW(io::write_stl(mesh, dir.file("keep.stl")), Error);
  EXPECT_EQ(read_bytes(dir.file("keep.stl")), before);
}

}  // namespace
}  // namespace deflash::mesh::test
