# Benchmarks: run by hand (see docs/benchmarks.md), never as tests.
deflash_add_components(io codec transport segmentation pipeline seams mesh process pathfit verify cell-view)
