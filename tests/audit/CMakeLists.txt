# The audit recorder, verification and replay, as processes on loopback DDS. The independent-reader test
# runs tests/audit/reader (Node.js: @mcap/core, @foxglove/omgidl-serialization), installed with `npm ci`
# into the build tree on first use.
if(TARGET deflash-recorder AND TARGET deflash-audit AND TARGET deflash-replay AND TARGET deflash_cell_harness)
  deflash_test(test_audit SOURCES recorder_support.cpp recorder_test.cpp chain_test.cpp replay_test.cpp
    DEPENDS deflash_cell_harness deflash::audit deflash::bus nlohmann_json::nlohmann_json
    LABELS audit TIMEOUT 900)
  add_dependencies(test_audit deflash-recorder deflash-audit deflash-replay)
  target_compile_definitions(test_audit PRIVATE DEFLASH_TEST_READER_DIR="${CMAKE_CURRENT_BINARY_DIR}/reader")
  foreach(file package.json package-lock.json read-mcap.mjs)
    configure_file(reader/${file} ${CMAKE_CURRENT_BINARY_DIR}/reader/${file} COPYONLY)
  endforeach()
endif()
