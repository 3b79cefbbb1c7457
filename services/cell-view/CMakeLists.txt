# cell-view: the operator's web page of a cell (jobs, flash, path, workers, robot; release and abort).
# The page's files (web/) are compiled into the binary, so the service needs no files and no network.
find_package(OpenSSL REQUIRED COMPONENTS SSL Crypto)
# Debian builds cpp-httplib as a library (with OpenSSL, zlib and Brotli); its pkg-config file has the macros
# the header must be read with.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
set(cell_view_web index.html app.js app.css)
set(cell_view_web_files)
foreach(file ${cell_view_web})
  list(APPEND cell_view_web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/${file})
endforeach()
string(REPLACE ";" "|" cell_view_web_arg "${cell_view_web_files}")  # a list would split the command line
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp "-DFILES=${cell_view_web_arg}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${cell_view_web_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "embedding the cell-view page" VERBATIM)

# The service without its main(): the tests drive the HTTP side in-process.
add_library(deflash_cell_view STATIC cell_state.cpp users.cpp http_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(deflash_cell_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deflash_cell_view PUBLIC deflash::service nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
deflash_warnings(deflash_cell_view)

add_executable(deflash-cell-view main.cpp)
target_link_libraries(deflash-cell-view PRIVATE deflash_cell_view deflash::service deflash::io)
target_compile_definitions(deflash-cell-view PRIVATE DEFLASH_CHECKOUT_DIR="${PROJECT_SOURCE_DIR}")
deflash_warnings(deflash-cell-view)
