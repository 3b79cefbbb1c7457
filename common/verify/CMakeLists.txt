# Post-grind verification: residual flash and gouges of a scan after grinding against the reference, the
# verdict and the re-grind plan (deflash.verify/1). No DDS here: `deflash verify` and the services wrap it.
deflash_library(verify
  SOURCES src/verify.cpp src/verify_json.cpp
  PUBLIC_DEPENDS deflash::core deflash::pipeline deflash::pathfit
  PRIVATE_DEPENDS deflash::io deflash::registration deflash::segmentation deflash::geometry nlohmann_json::nlohmann_json)
