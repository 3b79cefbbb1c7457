deflash_test(test_pipeline SOURCES pipeline_test.cpp options_test.cpp
  DEPENDS deflash::pipeline deflash::evaluation deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json
  TIMEOUT 600)

# The command itself, as a child process (where tools/deflash is part of the build).
if(TARGET deflash)
  deflash_test(test_deflash_cli SOURCES cli_test.cpp
    DEPENDS deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json TIMEOUT 600)
  add_dependencies(test_deflash_cli deflash)
  target_compile_definitions(test_deflash_cli PRIVATE DEFLASH_EXE="$<TARGET_FILE:deflash>")
endif()
