#pragma once
// Shared by the DDS integration tests: vendor pairs, a partition per test so
// parallel tests never see each other's samples, and waiting for discovery.
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <unistd.h>

#include <gtest/gtest.h>

#include "panoptes/bus/bus.hpp"

namespace panoptes::testing {

struct VendorPair {
  bus::Vendor pub;
  bus::Vendor sub;
};

inline std::string pairName(const ::testing::TestParamInfo<VendorPair>& info) {
  auto n = [](bus::Vendor v) { return v == bus::Vendor::FastDds ? std::string("Fast") : std::string("Cyclone"); };
  return n(info.param.pub) + "To" + n(info.param.sub);
}

inline const VendorPair kAllPairs[] = {
    {bus::Vendor::FastDds, bus::Vendor::FastDds},
    {bus::Vendor::CycloneDds, bus::Vendor::CycloneDds},
    {bus::Vendor::FastDds, bus::Vendor::CycloneDds},
    {bus::Vendor::CycloneDds, bus::Vendor::FastDds},
};

// A partition unique to this process and test.
inline std::string uniquePartition() {
  const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(t ? t->name() : "x") + "-" + std::to_string(getpid());
  for (char& c : name)
    if (c == '/') c = '_';
  return "test-" + name;
}

// The domain for integration tests (PANOPTES_TEST_DOMAIN overrides).
inline std::uint32_t testDomain() {
  const char* d = std::getenv("PANOPTES_TEST_DOMAIN");
  return d ? static_cast<std::uint32_t>(std::atoi(d)) : 42u;
}

inline std::unique_ptr<bus::Participant> openParticipant(bus::Vendor v, const std::string& partition) {
  bus::ParticipantOptions o;
  o.vendor = v;
  o.domain_id = testDomain();
  o.partition = partition;
  return bus::Participant::open(o);
}

// Waits until `pred` holds, up to `timeout`, trying it every `poll`;
// returns whether it held.
template <class Pred>
bool waitUntil(Pred pred, std::chrono::milliseconds timeout = std::chrono::seconds(10),
               std::chrono::milliseconds poll = std::chrono::milliseconds(10)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(poll);
  }
  return pred();
}

// A publishing and a subscribing participant of the vendor pair under
// test, in a partition of their own; the subscriber goes first.
class ParticipantPairTest : public ::testing::TestWithParam<VendorPair> {
 protected:
  void SetUp() override {
    partition_ = uniquePartition();
    pub_ = openParticipant(GetParam().pub, partition_);
    sub_ = openParticipant(GetParam().sub, partition_);
  }
  void TearDown() override {
    sub_.reset();
    pub_.reset();
  }
  std::string partition_;
  std::unique_ptr<bus::Participant> pub_, sub_;
};

}  // namespace panoptes::testing
