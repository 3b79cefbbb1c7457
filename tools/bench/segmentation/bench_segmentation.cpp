// Speed and accuracy of the segmentation stage at production size: ~600k scan points against a ~200k
// point reference (cylinder R 40 mm, H 40 mm, parting-line fin, noise sigma 0.02 mm, specks).
// Usage: bench_segmentation [repeats] [output.png]   (OMP_NUM_THREADS=2 for the 2-core budget)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <ctime>

#include "cylinder_scene.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/segmentation/height_map.hpp"
#include "deflash/segmentation/point_cloud_surface.hpp"
#include "deflash/segmentation/segmentation.hpp"

using namespace deflash;
using namespace deflash::segmentation;

namespace {

double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

// Best wall time of `repeats` runs; also prints the process CPU time of that run divided by the thread
// count — the wall time the run would take on idle cores (the benchmark machine may be shared).
double best_ms(int repeats, const std::function<void()>& body) {
  double best = 1e300, best_cpu = 0;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    body();
    const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (wall < best) {
      best = wall;
      best_cpu = (cpu_ms() - c0) / geometry::thread_count();
    }
  }
  std::printf("[cpu/threads %8.1f ms] ", best_cpu);
  return best;
}

// Hides the PointCloudSurface type, so signed_distances() takes the generic per-point path.
struct Opaque final : geometry::Surface {
  const geometry::Surface& inner;
  explicit Opaque(const geometry::Surface& s) : inner(s) {}
  geometry::SurfacePoint closest(const Point3f& q) const override { return inner.closest(q); }
};

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 3;
  test::SceneOptions o;
  o.radius_mm = 40;
  o.height_mm = 40;
  o.scan_spacing_mm = 0.18;
  o.fins = {{0.3, 2.1, 1.5}, {3.2, 5.6, 0.8}};
  const test::Scene scene = test::make_scene(o);
  std::printf("threads %d, scan %zu points, reference %zu points\n", geometry::thread_count(), scene.scan.size(),
              scene.reference.size());

  const PointCloudSurface surface(scene.reference, scene.reference_normals);
  std::vector<float> distance;
  const double t_batch = best_ms(repeats, [&] { distance = surface.signed_distances(scene.scan); });
  std::printf("signed distances, batch (Morton order + neighbourhood reuse): %8.1f ms\n", t_batch);
  const Opaque opaque(surface);
  const double t_generic = best_ms(repeats, [&] { (void)signed_distances(opaque, scene.scan); });
  std::printf("signed distances, closest() per point in Morton order:       %8.1f ms\n", t_generic);
  const double t_plain = best_ms(1, [&] {
    std::vector<float> d(scene.scan.size());
    geometry::parallel_for(scene.scan.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) d[i] = float(surface.closest(scene.scan[i]).signed_distance_mm);
    });
  });
  std::printf("signed distances, closest() per point in input order:        %8.1f ms\n", t_plain);
  PointCloudSurfaceOptions pca;
  pca.normal = NormalEstimate::Pca;
  const PointCloudSurface surface_pca(scene.reference, scene.reference_normals, pca);
  std::vector<float> distance_pca;
  const double t_pca = best_ms(repeats, [&] { distance_pca = surface_pca.signed_distances(scene.scan); });
  std::printf("signed distances, batch, PCA normal k = 20:                  %8.1f ms\n", t_pca);

  SegmentationOptions options;
  FlashSegmentation seg;
  const double t_seg = best_ms(repeats, [&] { seg = segment_flash(scene.scan, distance, options); });
  std::printf("segment_flash (spacing estimate, SOR, clustering, stats):    %8.1f ms\n", t_seg);
  const double t_spacing = best_ms(repeats, [&] { (void)estimate_scan_spacing(scene.scan); });
  std::printf("  of which estimate_scan_spacing:                            %8.1f ms (%.4f mm)\n", t_spacing,
              seg.scan_spacing_mm);

  for (const auto& [name, d] : {std::pair<const char*, const std::vector<float>*>{"plane k=6", &distance},
                                {"pca k=20", &distance_pca}}) {
    const FlashSegmentation s = name == std::string("plane k=6") ? seg : segment_flash(scene.scan, *d, options);
    std::size_t tp = 0, fp = 0, fn = 0;
    double abs_error = 0;
    std::size_t error_count = 0;
    for (std::size_t i = 0; i < scene.scan.size(); ++i) {
      const bool truth = !scene.speck[i] && scene.true_height_mm[i] > options.tolerance_mm;
      const bool found = s.classes[i] == PointClass::Flash;
      tp += truth && found;
      fp += !truth && found;
      fn += truth && !found;
      if (found && truth) {
        abs_error += std::abs(double((*d)[i]) - scene.true_height_mm[i]);
        ++error_count;
      }
    }
    std::printf("%-10s precision %.5f recall %.5f height MAE %.5f mm; %zu regions, %zu flash, %zu outliers, max %.3f mm\n",
                name, double(tp) / double(tp + fp), double(tp) / double(tp + fn), abs_error / double(error_count),
                s.regions.size(), s.flash.size(), s.outliers.size(), s.height.max_mm);
  }

  const std::string png = argc > 2 ? argv[2] : "/tmp/bench_segmentation_heightmap.png";
  const ImageProjection projection = projection_along(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  const double t_png = best_ms(repeats, [&] {
    (void)write_height_map_png(png, scene.scan, seg.classes, distance, projection, 0.1);
  });
  std::printf("write_height_map_png (%s):  %8.1f ms\n", png.c_str(), t_png);
  return 0;
}
