add_executable(bench_io bench_io.cpp)
target_link_libraries(bench_io PRIVATE deflash::io deflash::synthetic)
deflash_warnings(bench_io)
