# Scoring a pipeline run against a synthetic casting's ground truth (tests and benchmarks; not linked into
# the product).
deflash_library(evaluation
  SOURCES src/casting_score.cpp
  PUBLIC_DEPENDS deflash::synthetic deflash::geometry)
