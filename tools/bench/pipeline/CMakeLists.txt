# bench_pipeline: accuracy against ground truth and time per stage, in process (docs/benchmarks.md).
# run.sh and open3d_peer.py: the command-line run over scan sizes and the Open3D peer (README.md here).
add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE deflash::pipeline deflash::evaluation deflash::synthetic CLI11::CLI11)
deflash_warnings(bench_pipeline)
