find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

deflash_library(mcap
  SOURCES src/mcap.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS ZLIB::ZLIB PkgConfig::ZSTD)
