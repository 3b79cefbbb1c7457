add_executable(deflash-cloud deflash_cloud.cpp)
target_link_libraries(deflash-cloud PRIVATE deflash::bus deflash::io deflash::synthetic CLI11::CLI11)
# A checkout's own loopback configuration is the default bus configuration when CYCLONEDDS_URI is unset.
target_compile_definitions(deflash-cloud PRIVATE
  DEFLASH_DEFAULT_DDS_CONFIG="${PROJECT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml")
deflash_warnings(deflash-cloud)
