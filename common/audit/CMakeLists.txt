# deflash_audit: audit recordings as a hash chain of MCAP files (rotation, digests, recovery, verification).
# Knows nothing of DDS: the recorder tool feeds it bytes.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
deflash_library(audit
  SOURCES src/chain.cpp
  PUBLIC_DEPENDS deflash::core deflash::mcap
  PRIVATE_DEPENDS deflash::io OpenSSL::Crypto)
