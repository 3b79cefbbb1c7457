// Mesh sampling, MeshSurface construction and closest-point queries on a 50k-triangle torus: a timing
// printout (moved out of the unit tests). Run in Release, with OMP_NUM_THREADS=2 for the budget's 2 cores:
//   build/tools/bench/mesh/bench_mesh
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <vector>

#include "deflash/geometry/parallel.hpp"
#include "deflash/mesh/mesh_surface.hpp"
#include "deflash/mesh/sampling.hpp"
#include "mesh_test_support.hpp"

using namespace deflash;
using namespace deflash::mesh;
using namespace deflash::mesh::test;

int main() {
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  const TriangleMesh mesh = torus(60, 15, 250, 100);  // 50k triangles, ~0.5 mm edges... ~1.5 mm
  std::printf("mesh: %zu triangles, %zu vertices, threads %d\n", mesh.triangles.size(), mesh.vertices.size(),
              geometry::thread_count());
  auto cpu_ms = [](std::clock_t a) { return 1000.0 * double(std::clock() - a) / CLOCKS_PER_SEC; };
  std::clock_t c0 = std::clock();
  auto t0 = Clock::now();
  SampledSurface s = sample_surface(mesh, 200000, 1);
  auto t1 = Clock::now();
  std::printf("sample_surface 200k: %.1f ms wall, %.1f ms CPU\n", ms(t0, t1), cpu_ms(c0));
  c0 = std::clock();
  t0 = Clock::now();
  const MeshSurface surface(mesh);
  t1 = Clock::now();
  std::printf("MeshSurface build: %.1f ms wall, %.1f ms CPU\n", ms(t0, t1), cpu_ms(c0));
  const SampledSurface base = sample_surface(mesh, 600000, 2);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.02);
  std::uniform_real_distribution<double> off(-3, 3);
  std::vector<Point3f> near, band;
  for (std::size_t i = 0; i < base.points.size(); ++i) {
    near.push_back(pt(vec(base.points[i]) + vec(base.normals[i]) * noise(rng)));
    band.push_back(pt(vec(base.points[i]) + vec(base.normals[i]) * off(rng)));
  }
  std::vector<Point3f> shuffled = band;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  for (auto* set : {&near, &band, &shuffled}) {
    const char* name = set == &near ? "noise 0.02 mm, scan order" : set == &band ? "+-3 mm band, scan order" : "+-3 mm band, shuffled";
    double best = 1e9, best_cpu = 1e9;
    for (int rep = 0; rep < 3; ++rep) {
      const std::clock_t start_cpu = std::clock();
      t0 = Clock::now();
      const auto r = surface.closest_all(*set);
      t1 = Clock::now();
      best_cpu = std::min(best_cpu, 1000.0 * double(std::clock() - start_cpu) / CLOCKS_PER_SEC);
      best = std::min(best, ms(t0, t1));
    }
    std::printf("closest_all 600k (%s): %.1f ms wall, %.1f ms CPU\n", name, best, best_cpu);
  }
  return 0;
}
