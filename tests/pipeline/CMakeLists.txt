deflash_test(test_pipeline SOURCES pipeline_test.cpp options_test.cpp
  DEPENDS deflash::pipeline deflash::evaluation deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json
  TIMEOUT 600)
