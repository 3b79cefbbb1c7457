add_executable(bench_verify bench_verify.cpp)
target_link_libraries(bench_verify PRIVATE deflash::verify deflash::synthetic CLI11::CLI11)
deflash_warnings(bench_verify)
