# Benchmarks: run by hand (see docs/benchmarks.md), never as tests.
foreach(dir codec transport)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
