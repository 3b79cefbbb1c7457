# bench_cell_view: the page with 200 jobs and a 600k-point scan, in headless Chromium (docs/benchmarks.md).
if(TARGET deflash_cell_view)
  add_executable(bench_cell_view bench_cell_view.cpp)
  target_include_directories(bench_cell_view PRIVATE ${PROJECT_SOURCE_DIR}/tests/cell-view)
  target_link_libraries(bench_cell_view PRIVATE deflash_cell_view deflash::service CLI11::CLI11)
  deflash_warnings(bench_cell_view)
endif()
