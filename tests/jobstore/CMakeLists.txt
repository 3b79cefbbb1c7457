# The job store without a bus (milliseconds), and the durable cell: restarts of services and of the whole
# cell with the job store (needs every service, deflashctl and the store).
deflash_test(test_jobstore
  SOURCES job_store_test.cpp
  DEPENDS deflash::jobstore deflash::test_support
  LABELS jobstore
  TIMEOUT 60)
if(TARGET deflash_cell_harness AND TARGET deflash-job-store)
  deflash_test(test_durable_cell
    SOURCES durable_cell_test.cpp
    DEPENDS deflash_cell_harness
    LABELS cell jobstore
    TIMEOUT 600)
  add_dependencies(test_durable_cell deflash-job-store)
  target_compile_definitions(test_durable_cell PRIVATE DEFLASH_TEST_JOB_STORE="$<TARGET_FILE:deflash-job-store>")
endif()
