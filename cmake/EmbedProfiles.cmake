# Writes a .cpp holding the default DDS profiles as raw strings.
file(READ ${FASTDDS_XML} fast)
file(READ ${CYCLONEDDS_XML} cyclone)
file(WRITE ${OUT} "// Generated from deploy/dds by cmake/EmbedProfiles.cmake. Do not edit.\n"
  "namespace panoptes::bus::detail {\n"
  "extern const char* const kFastDdsLoopbackXml;\n"
  "extern const char* const kCycloneDdsLoopbackXml;\n"
  "const char* const kFastDdsLoopbackXml = R\"PANOPTES(${fast})PANOPTES\";\n"
  "const char* const kCycloneDdsLoopbackXml = R\"PANOPTES(${cyclone})PANOPTES\";\n"
  "}\n")
