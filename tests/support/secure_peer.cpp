// panoptes_test_peer: one DDS participant in a process of its own, for the
// DDS-Security tests (tests/integration/security_test.cpp). Cyclone DDS
// loads a domain's security configuration once per process (the first
// participant's permissions hold for every participant of the domain in
// it), so each identity of a test runs as its own process, as nodes do.
//
//   panoptes_test_peer --vendor fastdds|cyclonedds --domain D --partition P
//                      [--identity DIR --ca-dir DIR] --topic tracks2d|targets3d
//                      --publish N [--first-seq K] | --subscribe  [--seconds S]
//
// --identity DIR: the node's cert.pem, key.pem, permissions.p7s (from
// deploy/security/provision.sh); --ca-dir the site's CA and governance
// files. Without --identity, a participant with no security at all.
// Prints one line at the end:
//   created=1 matched=M published=N received=R low=L
// (L: the Tracks2D received whose frame_seq is below 1000: a test gives
// its rogues --first-seq 1000 to tell their samples from the genuine ones)
// or "created=0 error=..." when the middleware refused the participant or
// the endpoint (exit 0 either way: refusing is a result). Exit 2 on bad
// flags. Listens and sends on loopback only (the built-in profiles).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <type_traits>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

using namespace panoptes;

namespace {

template <class Msg>
int run(bus::Participant& p, bus::Topic topic, long publish, long first_seq, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  if (publish > 0) {
    bus::Publisher<Msg> pub(p, topic);
    // Wait for a match (up to the time given), then publish N, 20 ms apart.
    while (pub.matchedReaders() == 0 && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    long n = 0;
    for (long i = 1; i <= publish; ++i) {
      Msg m;
      if constexpr (std::is_same_v<Msg, msg::Tracks2D>) {
        m.set_camera_id("cam1");
        m.set_frame_seq(static_cast<std::uint64_t>(first_seq + i - 1));
        m.set_capture_time_ns(wallNs());
      } else {
        m.set_time_ns(wallNs());
      }
      if (pub.publish(m, std::is_same_v<Msg, msg::Tracks2D> ? "cam1" : "", wallNs())) ++n;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pub.flush(std::chrono::milliseconds(1000));
    while (std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::printf("created=1 matched=%d published=%ld received=0 low=0\n", pub.matchedReaders(), n);
  } else {
    bus::Subscriber<Msg> sub(p, topic, {}, 4096);
    int matched = 0;
    long low = 0;
    while (std::chrono::steady_clock::now() < end) {
      matched = std::max(matched, sub.matchedWriters());
      while (auto s = sub.take()) {
        if constexpr (std::is_same_v<Msg, msg::Tracks2D>) low += s->msg.frame_seq() < 1000 ? 1 : 0;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::printf("created=1 matched=%d published=0 received=%llu low=%ld\n", matched,
                static_cast<unsigned long long>(sub.stats().received), low);
  }
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  bus::ParticipantOptions o;
  std::string identity, ca_dir, topic;
  long publish = 0, first_seq = 1;
  bool subscribe = false;
  double seconds = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "panoptes_test_peer: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--vendor") {
      const std::string v = next();
      o.vendor = v == "fastdds" ? bus::Vendor::FastDds : bus::Vendor::CycloneDds;
    } else if (a == "--domain") {
      o.domain_id = static_cast<std::uint32_t>(std::atoi(next().c_str()));
    } else if (a == "--partition") {
      o.partition = next();
    } else if (a == "--identity") {
      identity = next();
    } else if (a == "--ca-dir") {
      ca_dir = next();
    } else if (a == "--topic") {
      topic = next();
    } else if (a == "--publish") {
      publish = std::atol(next().c_str());
    } else if (a == "--first-seq") {
      first_seq = std::atol(next().c_str());
    } else if (a == "--subscribe") {
      subscribe = true;
    } else if (a == "--seconds") {
      seconds = std::atof(next().c_str());
    } else {
      std::fprintf(stderr, "panoptes_test_peer: unknown flag %s\n", a.c_str());
      return 2;
    }
  }
  if ((publish > 0) == subscribe || (topic != "tracks2d" && topic != "targets3d")) {
    std::fprintf(stderr, "panoptes_test_peer: give --topic tracks2d|targets3d and one of --publish N, --subscribe\n");
    return 2;
  }
  if (!identity.empty()) o.security = bus::ParticipantOptions::Security::provisioned(ca_dir, identity);
  o.name = identity.empty() ? "rogue" : identity.substr(identity.find_last_of('/') + 1);
  try {
    auto p = bus::Participant::open(o);
    return topic == "tracks2d" ? run<msg::Tracks2D>(*p, bus::Topic::Tracks2D, publish, first_seq, seconds)
                               : run<msg::Targets3D>(*p, bus::Topic::Targets3D, publish, first_seq, seconds);
  } catch (const std::exception& e) {
    std::string why = e.what();
    for (char& c : why)
      if (c == '\n') c = ' ';
    std::printf("created=0 error=%s\n", why.c_str());
    std::fflush(stdout);
    return 0;
  }
}
