// The bus envelope on receipt, for both vendors, without DDS: input = a
// topic selector byte, then the CDR bytes of an Envelope. Each vendor's
// decoding of the bytes into a RawSample (envelope_codec.hpp), then what
// every Subscriber does with it (bus::decodePayload: the key, the payload's
// parse and checks). Property: where both vendors take the bytes, they read
// the same sample (a Fast DDS and a Cyclone DDS node must interoperate).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "check.hpp"
#include "envelope_codec.hpp"
#include "messages.hpp"
#include "panoptes/bus/typed.hpp"

namespace {

struct Seen {
  std::string key, payload;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0, sent_ns = 0;
  std::string why;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoptes;
  if (size < 1) return 0;
  const int topic = data[0];
  const std::span<const std::uint8_t> cdr(data + 1, size - 1);
  auto use = [&](std::optional<Seen>* out) {
    return [out, topic](const bus::RawSample& raw) {
      Seen s{std::string(raw.key), std::string(reinterpret_cast<const char*>(raw.payload.data()), raw.payload.size()),
             raw.seq, raw.stamp_ns, raw.sent_ns, {}};
      fuzz::forTopic(topic, [&](auto& msg) { s.why = bus::decodePayload(raw, &msg); });
      *out = std::move(s);
    };
  };
  std::optional<Seen> fast, cyclone;
  const bool fast_ok = fuzz::decodeFastDds(cdr, use(&fast));
  const bool cyclone_ok = fuzz::decodeCyclone(cdr, use(&cyclone));
  if (!fast_ok || !cyclone_ok) return 0;
  const Seen& f = *fast;
  const Seen& c = *cyclone;
  auto same = [&] {
    if (f.seq != c.seq || f.stamp_ns != c.stamp_ns || f.sent_ns != c.sent_ns || f.payload != c.payload) return false;
    const auto nul = f.key.find('\0');
    if (nul == std::string::npos) return f.key == c.key && f.why == c.why;
    // A key with a NUL inside: Cyclone's C binding reads it to the NUL, Fast
    // DDS keeps it whole and the bus refuses it (not a plain id). Harmless:
    // the sender could have sent the shorter key itself.
    return c.key == f.key.substr(0, nul) && !f.why.empty();
  };
  if (!same()) {
    for (const auto* x : {&f, &c})
      std::fprintf(stderr, "%s: key '%s' (%zu bytes), seq %llu, stamp %lld, sent %lld, payload %zu bytes, %s\n",
                   x == &f ? "fastdds" : "cyclonedds", bus::printable(x->key).c_str(), x->key.size(),
                   static_cast<unsigned long long>(x->seq), static_cast<long long>(x->stamp_ns),
                   static_cast<long long>(x->sent_ns), x->payload.size(), x->why.empty() ? "accepted" : x->why.c_str());
    FUZZ_CHECK(!"the vendors read the same bytes differently");
  }
  return 0;
}
