// Every bus payload parser and bus::checkPayload, as a Subscriber runs them
// on a received sample (bus::decodePayload): input = a topic selector byte,
// then the protobuf payload. Properties: a sample that is accepted is
// accepted again after a serialize/parse round trip (a relay or recorder
// passing it on does not turn it malformed, nor loses it more elements),
// and checkPayload takes what decodePayload kept (its bad elements dropped).
#include <cstddef>
#include <cstdint>
#include <string>

#include "check.hpp"
#include "messages.hpp"
#include "panoptes/bus/typed.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoptes;
  if (size < 1) return 0;
  bus::RawSample raw;
  raw.key = "cam1";
  raw.seq = 1;
  raw.payload = std::span<const std::uint8_t>(data + 1, size - 1);
  fuzz::forTopic(data[0], [&](auto& msg) {
    const std::string why = bus::decodePayload(raw, &msg);
    if (!why.empty()) return;
    FUZZ_CHECK(bus::checkPayload(msg).empty());
    const std::string again = msg.SerializeAsString();
    std::decay_t<decltype(msg)> copy;
    bus::RawSample raw2 = raw;
    raw2.payload = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(again.data()), again.size());
    bus::Dropped dropped;
    FUZZ_CHECK(bus::decodePayload(raw2, &copy, &dropped).empty());
    FUZZ_CHECK(dropped.count == 0);  // what was kept has nothing left to drop
  });
  return 0;
}
