# Algorithm libraries. None of them knows about DDS except dds/ itself; services glue them together.
add_subdirectory(core)
add_subdirectory(synthetic)
foreach(dir io codec dds)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
