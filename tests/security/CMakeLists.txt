# DDS Security: the site deploy/security makes, what Cyclone and the startup check refuse, and a secure cell
# (deploy/cell up --secure) with its recorder, run once. Needs the cell's binaries and the audit tool.
if(TARGET deflash_cell_harness AND TARGET deflash-recorder AND TARGET deflash-audit)
  deflash_test(test_security SOURCES security_test.cpp ../dds/dds_test_support.cpp
    DEPENDS deflash_cell_harness deflash::dds
    LABELS security TIMEOUT 300)
  target_include_directories(test_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/dds)
  # The site is made once when building (init runs ~40 openssl commands, ~1-2 s); tests that break files
  # work on copies of it.
  set(site ${CMAKE_CURRENT_BINARY_DIR}/site)
  add_custom_command(OUTPUT ${site}/crl.pem
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${site}
    COMMAND ${PROJECT_SOURCE_DIR}/deploy/security init --site ${site}
    DEPENDS ${PROJECT_SOURCE_DIR}/deploy/security
    COMMENT "deploy/security init for the security tests" VERBATIM)
  add_custom_target(test_security_site DEPENDS ${site}/crl.pem)
  add_dependencies(test_security test_security_site deflash-recorder deflash-audit)
  target_compile_definitions(test_security PRIVATE DEFLASH_DDS_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             DEFLASH_TEST_SECURITY_SITE="${site}")
endif()
