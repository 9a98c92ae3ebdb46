// Fast DDS side of envelope_codec.hpp: the type support the backend
// registers (fastddsgen's EnvelopePubSubType behind bus::detail::EnvelopeType).
#include <cstring>

#include "bus/fastdds_envelope_type.hpp"  // the backend's own type support
#include "envelope.h"
#include "envelope_codec.hpp"

namespace panoptes::fuzz {

namespace rtps = eprosima::fastrtps::rtps;

bool decodeFastDds(std::span<const std::uint8_t> cdr, const UseSample& use) {
  rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(cdr.size()));
  if (!cdr.empty()) std::memcpy(payload.data, cdr.data(), cdr.size());
  payload.length = static_cast<std::uint32_t>(cdr.size());
  bus::detail::EnvelopeType type;
  panoptes::wire::Envelope env;
  if (!type.deserialize(&payload, &env)) return false;
  bus::RawSample s;
  s.key = env.key();
  s.seq = env.seq();
  s.stamp_ns = env.stamp_ns();
  s.sent_ns = env.sent_ns();
  s.payload = std::span<const std::uint8_t>(env.payload().data(), env.payload().size());
  use(s);
  return true;
}

std::vector<std::uint8_t> encodeFastDds(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns,
                                        std::int64_t sent_ns, std::span<const std::uint8_t> payload) {
  panoptes::wire::Envelope env;
  env.key(std::string(key));
  env.seq(seq);
  env.stamp_ns(stamp_ns);
  env.sent_ns(sent_ns);
  env.payload().assign(payload.begin(), payload.end());
  panoptes::wire::EnvelopePubSubType type;
  rtps::SerializedPayload_t out(type.getSerializedSizeProvider(&env)());
  if (!type.serialize(&env, &out)) return {};
  return {out.data, out.data + out.length};
}

}  // namespace panoptes::fuzz
