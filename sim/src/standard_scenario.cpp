// The built-in standard scenario (deploy/scenarios/standard.pbtxt).
#include <stdexcept>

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

}  // namespace panoptes::sim
