#pragma once
// Internal: the Envelope's Fast DDS type support, as the backend registers
// it. fastddsgen's deserialize catches only fastcdr's NotEnoughMemoryException;
// a sample whose encapsulation header is not CDR (a first byte other than 0,
// as one stray or hostile packet has) makes fastcdr throw BadParamException,
// which nothing catches on Fast DDS's receive thread: std::terminate, the
// node is gone (found by tests/fuzz/fuzz_envelope; the regression seed is
// corpus/envelope/regress-bad-encapsulation). Here every fastcdr exception is
// a refused sample, as Cyclone DDS refuses one.
#include <fastcdr/exceptions/Exception.h>

#include "envelopePubSubTypes.h"

namespace panoptes::bus::detail {

class EnvelopeType final : public panoptes::wire::EnvelopePubSubType {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return panoptes::wire::EnvelopePubSubType::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

}  // namespace panoptes::bus::detail
