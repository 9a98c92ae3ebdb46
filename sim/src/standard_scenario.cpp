// The built-in standard scenario (deploy/scenarios/standard.pbtxt), and
// scenarios by name or file.
#include <stdexcept>

#include "panoptes/common/config.hpp"

#include <google/protobuf/text_format.h>

#include "panoptes/sim/world.hpp"

namespace panoptes::sim {

namespace detail {
extern const char* const kStandardScenarioText;
}

config::Scenario standardScenario() {
  config::Scenario s;
  // The text is checked by the tests at build time; failing here means the
  // embedded file is broken, a programming error.
  if (!google::protobuf::TextFormat::ParseFromString(detail::kStandardScenarioText, &s))
    throw std::logic_error("embedded deploy/scenarios/standard.pbtxt does not parse");
  return s;
}

std::optional<config::Scenario> scenarioFrom(const std::string& name_or_file, std::string* error) {
  if (name_or_file == "standard") return standardScenario();
  config::Diagnostics diagnostics;
  config::Scenario s;
  const auto text = config::readFile(name_or_file, &diagnostics);
  if (text && config::parseTextProto(*text, name_or_file, &s, &diagnostics)) return s;
  if (error != nullptr) *error = diagnostics.str();
  return std::nullopt;
}

}  // namespace panoptes::sim
