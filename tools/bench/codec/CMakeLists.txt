# bench_codec: Draco encode/decode speed, size and measured error on synthetic raster scans (docs/benchmarks.md).
add_executable(bench_codec bench_codec.cpp)
target_link_libraries(bench_codec PRIVATE deflash::codec deflash::synthetic CLI11::CLI11 nlohmann_json::nlohmann_json)
deflash_warnings(bench_codec)
