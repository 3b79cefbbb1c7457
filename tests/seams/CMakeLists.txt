deflash_test(test_seams SOURCES seams_test.cpp
  DEPENDS deflash::seams deflash::synthetic deflash::test_support TIMEOUT 600)

# The command itself, as a child process (where tools/deflash is part of the build).
if(TARGET deflash)
  deflash_test(test_deflash_seams_cli SOURCES cli_test.cpp
    DEPENDS deflash::seams deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json TIMEOUT 600)
  add_dependencies(test_deflash_seams_cli deflash)
  target_compile_definitions(test_deflash_seams_cli PRIVATE DEFLASH_EXE="$<TARGET_FILE:deflash>")
endif()
