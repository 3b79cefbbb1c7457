# The bus messages built from and read into the deflash value types (the one place that knows both).
deflash_library(bus SOURCES src/cloud_message.cpp src/sample_keys.cpp
  PUBLIC_DEPENDS deflash::codec deflash::dds deflash::idl)
