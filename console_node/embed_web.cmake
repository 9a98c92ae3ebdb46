# Writes a C++ file with the console's web files (HTML, CSS, JavaScript) as
# raw strings, served by console_node from memory.
# cmake -DDIR=<web folder> -DFILES="a.html;b.js" -DOUT=<file.cpp> -P embed_web.cmake
set(_body "")
foreach(_f IN LISTS FILES)
  file(READ "${DIR}/${_f}" _text)
  string(FIND "${_text}" ")panoptesweb\"" _clash)
  if(NOT _clash EQUAL -1)
    message(FATAL_ERROR "${_f} holds the raw-string delimiter )panoptesweb\"")
  endif()
  string(APPEND _body "    {\"/${_f}\", R\"panoptesweb(${_text})panoptesweb\"},\n")
endforeach()
file(WRITE "${OUT}.tmp"
  "// Generated from console_node/web by console_node/embed_web.cmake; do not edit.\n"
  "#include \"web_files.hpp\"\n"
  "namespace panoptes::console_node {\n"
  "const std::vector<WebFile>& webFiles() {\n"
  "  static const std::vector<WebFile> files = {\n"
  "${_body}"
  "  };\n"
  "  return files;\n"
  "}\n"
  "}  // namespace panoptes::console_node\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
