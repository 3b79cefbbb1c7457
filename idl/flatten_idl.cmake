# Writes OUTPUT: a C++ source defining deflash::bus::idl_text(), the whole bus contract as one
# self-contained IDL text (FILES in order, each once, their #include lines dropped). Recordings carry it as
# each channel's schema, so a reader needs nothing but the file. Run as `cmake -P` by idl/CMakeLists.txt.
set(text "")
foreach(file IN LISTS FILES)
  file(READ "${file}" content)
  string(REGEX REPLACE "(^|\n)#include[^\n]*" "\\1" content "${content}")
  get_filename_component(name "${file}" NAME)
  string(APPEND text "// ---- ${name}\n${content}\n")
endforeach()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from idl/*.idl by idl/flatten_idl.cmake; do not edit.\n"
  "#include \"bus_idl_text.hpp\"\n\n"
  "namespace deflash::bus {\n"
  "const char* idl_text() noexcept {\n"
  "  return R\"deflash_idl(${text})deflash_idl\";\n"
  "}\n"
  "}  // namespace deflash::bus\n")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
