// The site config loader from memory: input = the text of a site (or
// scenario) file, parsed and checked as a node loads it (config::parseSite:
// text format, every check, diagnostics with places). Properties: a site
// that loads has no diagnostics, one that does not has at least one, and
// every diagnostic names a place that is inside the text.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "check.hpp"
#include "panoptes/common/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoptes;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const config::LoadResult r = config::parseSite(text, "fuzz.pbtxt", "/nonexistent");
  FUZZ_CHECK(r.ok() == r.errors.empty());
  std::size_t lines = 1;
  for (char c : text) lines += c == '\n';
  for (const auto& d : r.errors.items()) {
    FUZZ_CHECK(d.file == "fuzz.pbtxt");
    FUZZ_CHECK(d.line >= 0 && static_cast<std::size_t>(d.line) <= lines);
    FUZZ_CHECK(!d.str().empty());
  }
  if (r.ok())
    for (const auto& cam : r.site->site.cameras()) (void)config::trackerFor(r.site->site, cam);
  return 0;
}
