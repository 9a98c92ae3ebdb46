// Cyclone DDS side of envelope_codec.hpp: what serdata_default does with a
// received sample (check the encapsulation header, dds_stream_normalize the
// rest in place, then dds_stream_read it into the C struct), on the
// idlc-generated descriptor.
#include <cstring>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/q_protocol.h>

#include "envelope.h"
#include "envelope_codec.hpp"

namespace panoptes::fuzz {

bool decodeCyclone(std::span<const std::uint8_t> cdr, const UseSample& use) {
  constexpr std::uint32_t kMax = 1u << 30;
  if (cdr.size() < 4 || cdr.size() > kMax) return false;
  // Encapsulation: CDR_BE (0x0000) or CDR_LE (0x0001), XCDR1 (the envelope is @final).
  const unsigned id = (static_cast<unsigned>(cdr[0]) << 8) | cdr[1];
  if (id != 0x0000 && id != 0x0001) return false;
  const bool little = id == 0x0001;
  const bool bswap = little != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  // normalize works in place and wants the data aligned as it was received.
  std::vector<std::uint64_t> aligned((cdr.size() - 4 + 7) / 8 + 1);
  char* data = reinterpret_cast<char*>(aligned.data());
  const auto size = static_cast<std::uint32_t>(cdr.size() - 4);
  if (size > 0) std::memcpy(data, cdr.data() + 4, size);
  std::uint32_t off = 0;
  const std::uint32_t* ops = panoptes_wire_Envelope_desc.m_ops;
  if (!dds_stream_normalize_data(data, &off, size, bswap, CDR_ENC_VERSION_1, ops)) return false;
  panoptes_wire_Envelope env{};
  dds_istream_t is;
  dds_istream_init(&is, size, data, CDR_ENC_VERSION_1);
  dds_stream_read(&is, reinterpret_cast<char*>(&env), ops);
  dds_istream_fini(&is);
  bus::RawSample s;
  s.key = env.key ? std::string_view(env.key) : std::string_view();
  s.seq = env.seq;
  s.stamp_ns = env.stamp_ns;
  s.sent_ns = env.sent_ns;
  s.payload = std::span<const std::uint8_t>(env.payload._buffer, env.payload._length);
  use(s);
  dds_sample_free(&env, &panoptes_wire_Envelope_desc, DDS_FREE_CONTENTS);
  return true;
}

}  // namespace panoptes::fuzz
