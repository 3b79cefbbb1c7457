# Uses the analytic plate of tests/pathfit (plate.hpp).
add_executable(bench_pathfit bench_pathfit.cpp)
target_include_directories(bench_pathfit PRIVATE ${PROJECT_SOURCE_DIR}/tests/pathfit)
target_link_libraries(bench_pathfit PRIVATE deflash::pathfit)
deflash_warnings(bench_pathfit)
