# Plan + reach of a 600 mm path at 2 mm spacing (docs/benchmarks.md, issue 16).
add_executable(bench_process bench_process.cpp)
target_link_libraries(bench_process PRIVATE deflash::process)
deflash_warnings(bench_process)
