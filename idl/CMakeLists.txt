# The bus contract: OMG IDL compiled to C by Cyclone's idlc (/usr/bin/idlc, package cyclonedds-tools).
idlc_generate(TARGET deflash_idl
  FILES common.idl job.idl cloud.idl presence.idl
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}
  WARNINGS no-implicit-extensibility)
add_library(deflash::idl ALIAS deflash_idl)
target_link_libraries(deflash_idl INTERFACE CycloneDDS::ddsc)
