add_executable(bench_seams bench_seams.cpp)
target_link_libraries(bench_seams PRIVATE deflash::seams deflash::synthetic CLI11::CLI11)
deflash_warnings(bench_seams)
