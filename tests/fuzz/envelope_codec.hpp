#pragma once
// The Envelope's wire form as each vendor turns received bytes into it,
// without a participant: CDR (XCDR1, a 4-byte encapsulation header first)
// decoded by Fast DDS's generated type support or by Cyclone DDS's
// normalize-then-read of its type descriptor, exactly the calls each
// vendor makes on a received sample. Each decoder hands the result to the
// bus as the backend does (a RawSample: key, seq, stamps, payload).
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "panoptes/bus/bus.hpp"

namespace panoptes::fuzz {

using UseSample = std::function<void(const bus::RawSample&)>;

// False when the vendor refuses the bytes (the sample would be dropped).
bool decodeFastDds(std::span<const std::uint8_t> cdr, const UseSample& use);
bool decodeCyclone(std::span<const std::uint8_t> cdr, const UseSample& use);

// An Envelope serialized by Fast DDS (what a publisher puts on the wire),
// for the seed corpus.
std::vector<std::uint8_t> encodeFastDds(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns,
                                        std::int64_t sent_ns, std::span<const std::uint8_t> payload);

}  // namespace panoptes::fuzz
