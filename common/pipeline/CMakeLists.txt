# The in-process flash pipeline: reference + scan -> registration gate -> flash -> contour -> path, the
# report (deflash.report/1), its configuration file and its outputs. No DDS here: the services wrap it.
deflash_library(pipeline
  SOURCES src/options.cpp src/pipeline.cpp src/outputs.cpp src/report.cpp src/summary.cpp
  PUBLIC_DEPENDS deflash::core deflash::geometry deflash::registration deflash::segmentation deflash::pathfit deflash::robot deflash::process yaml-cpp
  PRIVATE_DEPENDS deflash::io deflash::mesh nlohmann_json::nlohmann_json)
