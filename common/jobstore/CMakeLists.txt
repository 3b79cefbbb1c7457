# The durable job store: every acknowledged job request, its latest stage results and statuses, in SQLite
# (WAL). DDS-free: the job-store service (services/job-store) puts what it keeps on the bus.
find_package(SQLite3 REQUIRED)
deflash_library(jobstore
  SOURCES src/job_store.cpp src/resume.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS SQLite::SQLite3)
