# Warnings are set per target, never globally (docs/architecture.md, Conventions).
# panoptes_warnings(<target>) turns on the project's warning set; generated
# code (protoc, fastddsgen, idlc output) is built without it.
function(panoptes_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
      -Woverloaded-virtual -Wformat=2 -Wimplicit-fallthrough>
    $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra>)
  if(PANOPTES_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
option(PANOPTES_WERROR "Treat warnings as errors" OFF)
