# The process-plan tests carry the label "process": ctest -L process runs them alone.
deflash_test(test_process
  SOURCES plan_test.cpp programs_test.cpp cell_job_test.cpp
  DEPENDS deflash::process
  LABELS process)
