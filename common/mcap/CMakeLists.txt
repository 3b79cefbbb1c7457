find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)  # CRC-32

deflash_library(mcap
  SOURCES src/mcap.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS PkgConfig::ZSTD PkgConfig::ISAL)
