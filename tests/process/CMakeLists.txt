# The process-plan tests carry the label "process": ctest -L process runs them alone.
deflash_test(test_process
  SOURCES plan_test.cpp programs_test.cpp cell_job_test.cpp
  DEPENDS deflash::process
  LABELS process)
# g++ 12 warns "may be used uninitialized" inside libstdc++'s own std::regex automaton (the programs' reader
# uses std::regex) when the sanitizers are on with optimization; a false positive in the library, not here.
set_source_files_properties(programs_test.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")

# The configuration keys of the cell (process:, robot.program_format, robot.reach, robot.collision).
deflash_test(test_process_options SOURCES options_test.cpp DEPENDS deflash::pipeline LABELS process)

# deflash run with a robot in the calibration, as a child process (where tools/deflash is part of the build).
if(TARGET deflash)
  deflash_test(test_process_cli SOURCES cli_test.cpp
    DEPENDS deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json LABELS process TIMEOUT 600)
  add_dependencies(test_process_cli deflash)
  target_compile_definitions(test_process_cli PRIVATE DEFLASH_EXE="$<TARGET_FILE:deflash>")
endif()
