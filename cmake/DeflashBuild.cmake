# Build settings shared by every deflash target.

# ccache where present: rebuilds after a branch switch or a clean tree are much faster.
find_program(DEFLASH_CCACHE ccache)
if(DEFLASH_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER "${DEFLASH_CCACHE}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${DEFLASH_CCACHE}")
endif()

# DEFLASH_SANITIZE=ON builds everything with AddressSanitizer and UndefinedBehaviorSanitizer
# (tools/test.sh builds a second tree this way and runs the whole suite in it).
option(DEFLASH_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(DEFLASH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings as errors on our own code only; generated sources and third-party headers are not ours to fix.
function(deflash_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror>)
endfunction()

# deflash_library(NAME SOURCES ... [DEPENDS ...]): a library under common/ whose public headers live in
# common/include-style folders next to the sources (include as <deflash/NAME/...>).
function(deflash_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPENDS;PRIVATE_DEPENDS" ${ARGN})
  add_library(deflash_${name} ${ARG_SOURCES})
  add_library(deflash::${name} ALIAS deflash_${name})
  target_include_directories(deflash_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(deflash_${name} PUBLIC ${ARG_PUBLIC_DEPENDS} PRIVATE ${ARG_PRIVATE_DEPENDS})
  deflash_warnings(deflash_${name})
endfunction()

# deflash_test(NAME SOURCES ... DEPENDS ... [LABELS ...]): a GoogleTest executable registered with ctest.
function(deflash_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPENDS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPENDS} GTest::gtest_main)
  deflash_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(properties TIMEOUT ${ARG_TIMEOUT} ENVIRONMENT "DEFLASH_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES ${properties} DISCOVERY_TIMEOUT 60)
endfunction()
include(GoogleTest)

# DEFLASH_ONLY=io;codec limits the optional component folders (common/, tests/, tools/bench/) to those
# named, so that one library can be built and tested while another is half-written. Empty: all of them.
set(DEFLASH_ONLY "" CACHE STRING "Component folders to build (empty: all)")
function(deflash_add_components)
  foreach(dir ${ARGN})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      if(NOT DEFLASH_ONLY OR dir IN_LIST DEFLASH_ONLY)
        add_subdirectory(${dir})
      endif()
    endif()
  endforeach()
endfunction()
