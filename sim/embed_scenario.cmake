# Writes a C++ file defining `const char* <NAME>` with the text of IN.
# cmake -DIN=<file> -DOUT=<file.cpp> -DNAME=<symbol> -P embed_scenario.cmake
file(READ "${IN}" _text)
file(WRITE "${OUT}.tmp"
  "// Generated from ${IN} at build time; do not edit.\n"
  "namespace panoptes::sim::detail {\n"
  "extern const char* const ${NAME};\n"
  "const char* const ${NAME} = R\"pbtxt(${_text})pbtxt\";\n"
  "}  // namespace panoptes::sim::detail\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
