// Point-cloud file reading and writing speed, every format, on a ~1M-point laser-profile raster scan with
// an intensity attribute (organized, so PCD files carry the grid with NaN cells).
//
//   build/tools/bench/io/bench_io [--dir DIR]     (default: the system temp dir; files are removed after)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>

#include "deflash/io/point_cloud_io.hpp"
#include "deflash/synthetic/raster_scan.hpp"

namespace {

using namespace deflash;

double milliseconds(const std::function<void()>& work) {
  const auto start = std::chrono::steady_clock::now();
  work();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path dir = std::filesystem::temp_directory_path();
  if (argc == 3 && std::strcmp(argv[1], "--dir") == 0) dir = argv[2];
  synthetic::RasterScanOptions options;
  options.points_per_profile = 1250;
  options.profiles = 820;
  options.add_intensity = true;
  const PointCloud cloud = synthetic::raster_scan(options);
  std::printf("%zu points (+ intensity) on a %u x %u grid; median of 3 runs\n\n", cloud.size(), cloud.grid.width,
              cloud.grid.height);
  std::printf("%-26s %10s %10s %10s\n", "format", "write ms", "read ms", "MB");

  struct Case {
    const char* name;
    const char* file;
    std::function<void(const std::filesystem::path&)> write;
  };
  const Case cases[] = {
      {"PLY binary little-endian", "bench.ply", [&](const auto& p) { io::write_ply(cloud, p); }},
      {"PLY binary big-endian", "bench.ply", [&](const auto& p) { io::write_ply(cloud, p, io::PlyFormat::BinaryBigEndian); }},
      {"PLY ascii", "bench.ply", [&](const auto& p) { io::write_ply(cloud, p, io::PlyFormat::Ascii); }},
      {"PCD binary", "bench.pcd", [&](const auto& p) { io::write_pcd(cloud, p); }},
      {"PCD binary_compressed", "bench.pcd", [&](const auto& p) { io::write_pcd(cloud, p, io::PcdFormat::BinaryCompressed); }},
      {"PCD ascii", "bench.pcd", [&](const auto& p) { io::write_pcd(cloud, p, io::PcdFormat::Ascii); }},
  };
  for (const Case& c : cases) {
    const auto path = dir / c.file;
    double write_ms[3], read_ms[3];
    for (int run = 0; run < 3; ++run) {
      write_ms[run] = milliseconds([&] { c.write(path); });
      read_ms[run] = milliseconds([&] {
        if (io::read_point_cloud(path).cloud.size() != cloud.size()) std::abort();
      });
    }
    std::sort(write_ms, write_ms + 3);
    std::sort(read_ms, read_ms + 3);
    std::printf("%-26s %10.1f %10.1f %10.1f\n", c.name, write_ms[1], read_ms[1],
                double(std::filesystem::file_size(path)) / 1e6);
    std::filesystem::remove(path);
  }
}
