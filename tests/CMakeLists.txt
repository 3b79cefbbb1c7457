# One folder of tests per library or concern; every test is registered with ctest.
foreach(dir core io codec dds transport)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
