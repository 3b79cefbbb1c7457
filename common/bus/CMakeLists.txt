# Encoded clouds on the bus (idl/cloud.idl) from and to the codec's and core's value types, without copying payloads;
# the owner of those conversions. The stage messages (idl/stages.idl, job.idl) are service/messages.hpp's.
deflash_library(bus SOURCES src/cloud_message.cpp src/sample_keys.cpp
  PUBLIC_DEPENDS deflash::codec deflash::dds deflash::idl)
