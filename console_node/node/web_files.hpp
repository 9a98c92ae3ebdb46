#pragma once
// The console's page, embedded at build time from console_node/web
// (console_node/embed_web.cmake).
#include <string_view>
#include <vector>

namespace panoptes::console_node {

struct WebFile {
  std::string_view path;  // "/index.html"
  std::string_view text;
};
const std::vector<WebFile>& webFiles();

}  // namespace panoptes::console_node
