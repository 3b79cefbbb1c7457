# Speed and accuracy of the distance batch and segmentation at production size (600k scan points, 200k
# reference points): OMP_NUM_THREADS=2 build/tools/bench/segmentation/bench_segmentation 3
add_executable(bench_segmentation bench_segmentation.cpp)
target_include_directories(bench_segmentation PRIVATE ${PROJECT_SOURCE_DIR}/tests/segmentation)
target_link_libraries(bench_segmentation PRIVATE deflash::segmentation OpenMP::OpenMP_CXX)
deflash_warnings(bench_segmentation)
