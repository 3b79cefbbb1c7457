# bench_transport: point-cloud throughput between two processes on loopback (run.sh compares with ddsperf).
find_package(ZLIB REQUIRED)  # CRC-32 of the payload, as the bus contract's payload_crc32 defines it
add_executable(bench_transport bench_transport.cpp)
target_link_libraries(bench_transport PRIVATE deflash::dds CLI11::CLI11 ZLIB::ZLIB)
target_compile_definitions(bench_transport PRIVATE
  DEFLASH_LOOPBACK_CONFIG="${PROJECT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml")
deflash_warnings(bench_transport)
