// bench_bus: latency and throughput of the Panoptes bus for each vendor pair,
// beside Cyclone DDS's own ddsperf measured in the same run at the same size.
//
//   latency    ping-pong, reported as round trip / 2 (a one-way estimate):
//              that is what ddsperf prints (its pong handler records
//              (now - ping's source time) / 2; check: its per-second "mean x
//              cnt" is 0.5 s). One ping in flight, the next sent from the pong
//              callback like ddsperf's listener mode. Reliable QoS: ping on
//              panoptes/tracks2d, pong on panoptes/targets3d (keep-last 8).
//              "typed": Publisher/Subscriber<msg::Frame> (protobuf serialise,
//              parse, payload checks: what nodes pay); "raw": RawWriter /
//              RawReader (the backend alone, no protobuf).
//              Beside it, CPU (user + system, both processes) per round trip:
//              on a busy machine that figure is distorted far less than latency.
//   throughput raw flood on panoptes/tracks2d (reliable, keep-last 8), as fast
//              as the writer takes it, bounded in time and count; the rate is
//              what the subscriber received, first to last sample. ddsperf
//              runs with the same history (-k 8), so like meets like. Two
//              floods: one sample per write() (each sent at once, as tracks
//              and statuses are), and bursts of --burst N samples per
//              writeMany() (packed into as few datagrams as fit, as ddsperf
//              packs its writes: it batches, dds_write_set_batch).
//
// The pong and the flood subscriber run in a separate process (this
// executable with --peer), on the second vendor of the pair, in a partition
// of this run's own. ddsperf runs with CYCLONEDDS_URI = the project's
// loopback profile, so nothing leaves this host.
//
//   bench_bus [--seconds S] [--brief] [--sizes 100,100k,921600] [--burst N]
//             [--pairs ff,cc,fc,cf] [--domain N] [--enforce] [--max-ratio X] [--no-ddsperf]
// --max-ratio X: exit 1 when a Cyclone->Cyclone figure of the targets is more
// than X times worse than ddsperf's in the same run (latency > X times
// ddsperf's, throughput < 1/X of it) or could not be measured: a bound for
// a noisy machine, far wider than the targets (--enforce).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "child_process.hpp"
#include "ddsperf.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"

#ifndef PANOPTES_CYCLONEDDS_LOOPBACK_XML
#error "PANOPTES_CYCLONEDDS_LOOPBACK_XML must name deploy/dds/cyclonedds-loopback.xml"
#endif

namespace panoptes::benchbus {
namespace {

using bus::Vendor;

constexpr bus::Topic kPingTopic = bus::Topic::Tracks2D;
constexpr bus::Topic kPongTopic = bus::Topic::Targets3D;
constexpr bus::Topic kFloodTopic = bus::Topic::Tracks2D;
constexpr double kMatchTimeoutS = 10;    // discovery on loopback takes ~0.02 s; 10 s means broken
constexpr Nanos kPingTimeoutNs = kNsPerSecond;  // a ping unanswered this long is counted lost and resent
constexpr Nanos kFirstPongTimeoutNs = 8 * kNsPerSecond;  // for the first pong (discovery, first heartbeat)
constexpr Nanos kFirstPingRetryNs = kNsPerSecond / 5;    // first ping resent this often until a pong comes
constexpr std::size_t kWarmupPings = 20;        // round trips after the first one dropped (caches, allocations)
constexpr std::size_t kMaxPings = 200'000;      // count bound of one latency measurement
constexpr std::uint64_t kMaxFloodSamples = 5'000'000;  // count bound of one flood

// ---------------------------------------------------------------- options

struct Pair {
  Vendor from;  // pinger / flood publisher (this process)
  Vendor to;    // ponger / flood subscriber (the --peer process)
};

std::string shortName(Vendor v) { return v == Vendor::FastDds ? "Fast" : "Cyclone"; }
std::string pairName(const Pair& p) { return shortName(p.from) + "->" + shortName(p.to); }

struct Options {
  double seconds = 3;
  bool brief = false;
  bool enforce = false;
  double max_ratio = 0;  // 0: off
  bool ddsperf = true;
  std::size_t burst = 100;  // samples per writeMany in the burst flood
  std::vector<std::size_t> sizes = {100, 102400, 921600};
  std::vector<Pair> pairs = {{Vendor::FastDds, Vendor::FastDds},
                             {Vendor::CycloneDds, Vendor::CycloneDds},
                             {Vendor::FastDds, Vendor::CycloneDds},
                             {Vendor::CycloneDds, Vendor::FastDds}};
  std::uint32_t domain = 77;
  // --peer mode
  bool peer = false;
  Vendor peer_vendor = Vendor::CycloneDds;
  std::string partition;
};

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// "100", "100k" (x1024, as ddsperf reads it), "1M".
std::optional<std::size_t> parseSize(const std::string& s) {
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (end == s.c_str()) return std::nullopt;
  const std::string unit(end);
  std::size_t mult = 1;
  if (unit == "k" || unit == "K" || unit == "KiB") mult = 1024;
  else if (unit == "M" || unit == "MiB") mult = 1024 * 1024;
  else if (!unit.empty()) return std::nullopt;
  const std::size_t n = static_cast<std::size_t>(v) * mult;
  if (n < 12 || n > 64u * 1024 * 1024) return std::nullopt;  // ddsperf's minimum; 64 MiB: surely a typo
  return n;
}

// "ff", "cc", "fc", "cf", or "fast-cyclone" style.
std::optional<Pair> parsePair(const std::string& s) {
  auto vendorOf = [](const std::string& v) -> std::optional<Vendor> {
    if (v == "f") return Vendor::FastDds;
    if (v == "c") return Vendor::CycloneDds;
    return bus::parseVendor(v);
  };
  std::string a, b;
  if (const auto dash = s.find_first_of("-:"); dash != std::string::npos) {
    a = s.substr(0, dash);
    b = s.substr(s.find_first_not_of("->:", dash));
  } else if (s.size() == 2) {
    a = s.substr(0, 1);
    b = s.substr(1, 1);
  }
  const auto va = vendorOf(a), vb = vendorOf(b);
  if (!va || !vb) return std::nullopt;
  return Pair{*va, *vb};
}

// A comma-separated flag value into `out`; false when absent, empty or any item is bad.
template <class T, class Parse>
bool parseList(const std::optional<std::string>& value, Parse parse, std::vector<T>& out) {
  if (!value) return false;
  out.clear();
  for (const auto& item : splitList(*value)) {
    const auto parsed = parse(item);
    if (!parsed) return false;
    out.push_back(*parsed);
  }
  return !out.empty();
}

void usage() {
  std::fprintf(stderr,
               "usage: bench_bus [--seconds S] [--brief] [--sizes 100,100k,921600] [--pairs ff,cc,fc,cf]\n"
               "                 [--burst N] [--domain N] [--enforce] [--max-ratio X] [--no-ddsperf]\n"
               "  --seconds S   per measurement (default 3)\n"
               "  --burst N     samples per writeMany in the burst flood (default 100; 1-10000)\n"
               "  --brief       0.4 s per measurement (CI)\n"
               "  --pairs       publisher vendor then subscriber vendor: f = Fast DDS, c = Cyclone DDS\n"
               "  --enforce     exit 1 when a target is missed or could not be measured\n"
               "  --max-ratio X exit 1 when a target's figure is X times worse than ddsperf's or not measured\n");
}

std::optional<Options> parseArgs(int argc, char** argv) {
  Options o;
  bool seconds_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::optional<std::string> {
      if (i + 1 >= argc) return std::nullopt;
      return std::string(argv[++i]);
    };
    if (a == "--seconds") {
      const auto v = value();
      if (!v || !(std::atof(v->c_str()) > 0)) return std::nullopt;
      o.seconds = std::atof(v->c_str());
      seconds_given = true;
    } else if (a == "--brief") {
      o.brief = true;
    } else if (a == "--enforce") {
      o.enforce = true;
    } else if (a == "--max-ratio") {
      const auto v = value();
      if (!v || !(std::atof(v->c_str()) >= 1)) return std::nullopt;
      o.max_ratio = std::atof(v->c_str());
    } else if (a == "--burst") {
      const auto v = value();
      const long n = v ? std::atol(v->c_str()) : 0;
      if (n < 1 || n > 10000) return std::nullopt;
      o.burst = static_cast<std::size_t>(n);
    } else if (a == "--no-ddsperf") {
      o.ddsperf = false;
    } else if (a == "--domain") {
      const auto v = value();
      if (!v) return std::nullopt;
      o.domain = static_cast<std::uint32_t>(std::atoi(v->c_str()));
    } else if (a == "--sizes") {
      if (!parseList(value(), parseSize, o.sizes)) return std::nullopt;
    } else if (a == "--pairs") {
      if (!parseList(value(), parsePair, o.pairs)) return std::nullopt;
    } else if (a == "--peer") {
      o.peer = true;
    } else if (a == "--vendor") {
      const auto v = value();
      const auto vendor = v ? bus::parseVendor(*v) : std::nullopt;
      if (!vendor) return std::nullopt;
      o.peer_vendor = *vendor;
    } else if (a == "--partition") {
      const auto v = value();
      if (!v) return std::nullopt;
      o.partition = *v;
    } else {
      return std::nullopt;
    }
  }
  if (o.brief && !seconds_given) o.seconds = 0.4;
  return o;
}

std::unique_ptr<bus::Participant> openParticipant(Vendor v, std::uint32_t domain, const std::string& partition) {
  bus::ParticipantOptions po;
  po.vendor = v;
  po.domain_id = domain;
  po.partition = partition;
  po.name = "bench_bus";
  return bus::Participant::open(po);  // built-in loopback profile
}

template <class Pred>
bool waitUntil(Pred pred, double timeout_s) {
  const Nanos end = steadyNs() + fromSeconds(timeout_s);
  while (!pred()) {
    if (steadyNs() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

// CPU time (user + system) of this process, ns.
Nanos processCpuNs() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  auto ns = [](const timeval& t) { return static_cast<Nanos>(t.tv_sec) * kNsPerSecond + t.tv_usec * 1000; };
  return ns(u.ru_utime) + ns(u.ru_stime);
}

// A Frame carrying exactly `size` bytes of pixels that passes the bus's
// payload checks: one GRAY8 row of `size` bytes (step = size).
msg::Frame pingFrame(std::size_t size) {
  msg::Frame f;
  f.set_camera_id("bench");
  f.set_width(static_cast<std::uint32_t>(std::min<std::size_t>(size, 16384)));
  f.set_height(1);
  f.set_step(static_cast<std::uint32_t>(size));
  f.set_encoding(msg::GRAY8);
  std::string data(size, '\0');
  for (std::size_t i = 0; i < size; ++i) data[i] = static_cast<char>(i * 131 + 7);
  f.set_data(std::move(data));
  return f;
}

// ---------------------------------------------------------------- peer mode
// Commands on stdin, one per line; replies on fd 3.
//   "pong typed" | "pong raw"  -> "ready" once matched both ways ... "stop" -> "stopped"
//   "sink"                     -> "ready" once matched ... "end N" -> "result COUNT FIRST_NS LAST_NS"

void reply(const std::string& line) {
  const std::string s = line + "\n";
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(3, s.data() + done, s.size() - done);
    if (n <= 0) std::exit(0);  // the benchmark is gone
    done += static_cast<std::size_t>(n);
  }
}

std::string nextCommand() {
  std::string line;
  if (!std::getline(std::cin, line)) std::exit(0);  // EOF: the benchmark is done or gone
  return line;
}

void servePong(bus::Participant& p, bool typed) {
  std::unique_ptr<bus::RawWriter> raw_out;
  std::unique_ptr<bus::RawReader> raw_in;
  std::unique_ptr<bus::Publisher<msg::Frame>> typed_out;
  std::unique_ptr<bus::Subscriber<msg::Frame>> typed_in;
  std::function<bool()> matched;
  if (typed) {
    typed_out = std::make_unique<bus::Publisher<msg::Frame>>(p, kPongTopic);
    auto* out = typed_out.get();
    typed_in = std::make_unique<bus::Subscriber<msg::Frame>>(
        p, kPingTopic, [out](bus::Sample<msg::Frame>&& s) { out->publish(s.msg, s.info.key, s.info.stamp_ns); });
    matched = [&] { return typed_out->matchedReaders() > 0 && typed_in->matchedWriters() > 0; };
  } else {
    raw_out = p.createWriter(kPongTopic);
    auto* out = raw_out.get();
    raw_in = p.createReader(kPingTopic, [out](const bus::RawSample& s) {
      out->write(s.key, s.seq, s.stamp_ns, s.sent_ns, s.payload);
    });
    matched = [&] { return raw_out->matchedReaders() > 0 && raw_in->matchedWriters() > 0; };
  }
  reply(waitUntil(matched, kMatchTimeoutS) ? "ready" : "nomatch");
  const Nanos cpu0 = processCpuNs();
  while (nextCommand() != "stop") {
  }
  const Nanos cpu = processCpuNs() - cpu0;
  typed_in.reset();  // readers first: no callback may run into a gone writer
  raw_in.reset();
  typed_out.reset();
  raw_out.reset();
  reply("stopped " + std::to_string(cpu));
}

void serveSink(bus::Participant& p) {
  std::mutex m;
  std::uint64_t count = 0;
  Nanos first = 0, last = 0;
  auto reader = p.createReader(kFloodTopic, [&](const bus::RawSample&) {
    const Nanos now = steadyNs();
    std::lock_guard lock(m);
    if (count++ == 0) first = now;
    last = now;
  });
  reply(waitUntil([&] { return reader->matchedWriters() > 0; }, kMatchTimeoutS) ? "ready" : "nomatch");
  std::uint64_t expect = 0;
  for (;;) {
    const std::string cmd = nextCommand();
    if (cmd.rfind("end ", 0) == 0) {
      expect = std::strtoull(cmd.c_str() + 4, nullptr, 10);
      break;
    }
  }
  // Until all arrived, or 0.5 s without a sample, or 5 s: reliable
  // keep-last may overwrite samples, so "all" need not come.
  const Nanos end_at = steadyNs();
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::lock_guard lock(m);
    const Nanos now = steadyNs();
    if (count >= expect || now - std::max(last, end_at) > kNsPerSecond / 2 || now - end_at > 5 * kNsPerSecond) break;
  }
  reader.reset();
  std::lock_guard lock(m);
  reply("result " + std::to_string(count) + " " + std::to_string(first) + " " + std::to_string(last));
}

int runPeer(const Options& o) {
  spdlog::set_level(spdlog::level::err);
  std::unique_ptr<bus::Participant> p;
  try {
    p = openParticipant(o.peer_vendor, o.domain, o.partition);
  } catch (const std::exception& e) {
    reply(std::string("error ") + e.what());
    return 1;
  }
  reply("hello");
  for (;;) {
    const std::string cmd = nextCommand();
    if (cmd == "pong typed" || cmd == "pong raw") servePong(*p, cmd == "pong typed");
    else if (cmd == "sink") serveSink(*p);
    else reply("error unknown command '" + cmd + "'");
  }
}

// ---------------------------------------------------------------- measurements

struct Latency {
  std::optional<double> p50_us, p99_us;  // round trip / 2
  std::uint64_t roundtrips = 0, lost = 0;
  // CPU (both processes, user + system) per round trip: robust to a busy
  // machine where wall-clock latency is mostly waiting for a core.
  std::optional<double> cpu_us_per_roundtrip;
  std::uint64_t all_roundtrips = 0;  // with the warm-up, for the CPU figure
  std::string note;
};

struct Flood {
  std::optional<double> samples_per_s, mbytes_per_s;  // received; MB = 1e6 bytes of payload
  std::uint64_t sent = 0, received = 0, write_failures = 0;
  std::string note;
};

// One ping in flight: the pong callback records round trip / 2 and sends the
// next ping; the measuring thread only resends after a lost ping and stops
// the loop at the deadline.
class PingLoop {
 public:
  using Send = std::function<void(std::uint64_t seq)>;
  explicit PingLoop(Send send) : send_(std::move(send)) {}

  void onPong(std::uint64_t seq) {
    const Nanos now = steadyNs();
    std::lock_guard lock(m_);
    if (!running_ || seq != expected_) return;  // late pong of a ping already given up
    ++all_roundtrips_;
    if (!measuring_) {
      // The first round trip opens the measurement: before it, a ping can
      // wait for the writer's next heartbeat (Fast DDS: 3 s) after discovery.
      measuring_ = true;
      first_seq_ = seq;
      deadline_ = now + measure_ns_;
    } else if (seq > first_seq_ + kWarmupPings) {
      half_rtt_us_.push_back(static_cast<double>(now - sent_at_) * 0.5e-3);
    }
    if (now >= deadline_ || half_rtt_us_.size() >= kMaxPings) {
      running_ = false;
      cv_.notify_all();
      return;
    }
    sendNextLocked(now);
  }

  Latency run(double seconds) {
    std::unique_lock lock(m_);
    measure_ns_ = fromSeconds(seconds);
    deadline_ = steadyNs() + kFirstPongTimeoutNs;  // until the first pong
    running_ = true;
    sendNextLocked(steadyNs());
    while (running_) {
      cv_.wait_for(lock, std::chrono::milliseconds(20));
      if (!running_) break;
      const Nanos now = steadyNs();
      if (now - sent_at_ > (measuring_ ? kPingTimeoutNs : kFirstPingRetryNs)) {
        if (measuring_) ++lost_;
        if (now >= deadline_) running_ = false;
        else sendNextLocked(now);
      }
    }
    Latency r;
    r.roundtrips = half_rtt_us_.size();
    r.all_roundtrips = all_roundtrips_;
    r.lost = lost_;
    if (!measuring_) {
      r.note = "no pong within " + std::to_string(kFirstPongTimeoutNs / kNsPerSecond) + " s";
    } else if (half_rtt_us_.empty()) {
      r.note = "no round trip after the warm-up";
    } else {
      r.p50_us = percentile(half_rtt_us_, 50);
      r.p99_us = percentile(half_rtt_us_, 99);
    }
    return r;
  }

 private:
  void sendNextLocked(Nanos now) {
    sent_at_ = now;
    send_(++expected_);
  }

  Send send_;
  std::mutex m_;
  std::condition_variable cv_;
  bool running_ = false, measuring_ = false;
  std::uint64_t expected_ = 0, first_seq_ = 0, lost_ = 0, all_roundtrips_ = 0;
  Nanos sent_at_ = 0, deadline_ = 0, measure_ns_ = 0;
  std::vector<double> half_rtt_us_;
};

// The --peer process of one vendor pair.
class Peer {
 public:
  static std::unique_ptr<Peer> start(Vendor v, const Options& o, const std::string& partition, std::string* error) {
    ChildProcess::Options co;
    co.argv = {"/proc/self/exe", "--peer", "--vendor", std::string(bus::vendorName(v)), "--domain",
               std::to_string(o.domain), "--partition", partition};
    char exe[4096];
    const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) co.argv[0].assign(exe, static_cast<std::size_t>(n));
    co.control = true;
    auto child = ChildProcess::spawn(co, error);
    if (!child) return nullptr;
    const auto hello = child->readReply(kMatchTimeoutS);
    if (hello != "hello") {
      *error = "peer (" + std::string(bus::vendorName(v)) + ") did not start: " + hello.value_or("no reply");
      return nullptr;
    }
    return std::unique_ptr<Peer>(new Peer(std::move(child)));
  }
  ~Peer() {
    child_->closeInput();
    if (!child_->waitExit(3.0)) child_->stop(1.0);
  }
  // Sends `cmd` and returns the reply (nullopt: no reply within timeout).
  std::optional<std::string> ask(const std::string& cmd, double timeout_s) {
    if (!child_->send(cmd)) return std::nullopt;
    return child_->readReply(timeout_s);
  }

 private:
  explicit Peer(std::unique_ptr<ChildProcess> c) : child_(std::move(c)) {}
  std::unique_ptr<ChildProcess> child_;
};

Latency measureLatency(bus::Participant& p, Peer& peer, std::size_t size, double seconds, bool typed) {
  std::unique_ptr<PingLoop> loop;
  std::function<bool()> matched;
  // Declared in this order so the readers (callbacks into `loop`) go first.
  std::unique_ptr<bus::Publisher<msg::Frame>> typed_out;
  std::unique_ptr<bus::RawWriter> raw_out;
  std::unique_ptr<bus::Subscriber<msg::Frame>> typed_in;
  std::unique_ptr<bus::RawReader> raw_in;
  msg::Frame frame = pingFrame(size);
  const std::vector<std::uint8_t> payload(frame.data().begin(), frame.data().end());
  if (typed) {
    typed_out = std::make_unique<bus::Publisher<msg::Frame>>(p, kPingTopic);
    loop = std::make_unique<PingLoop>([&](std::uint64_t seq) {
      frame.set_seq(seq);
      typed_out->publish(frame, "ping", wallNs());
    });
    typed_in = std::make_unique<bus::Subscriber<msg::Frame>>(
        p, kPongTopic, [&](bus::Sample<msg::Frame>&& s) { loop->onPong(s.msg.seq()); });
    matched = [&] { return typed_out->matchedReaders() > 0 && typed_in->matchedWriters() > 0; };
  } else {
    raw_out = p.createWriter(kPingTopic);
    loop = std::make_unique<PingLoop>([&](std::uint64_t seq) {
      const Nanos now = wallNs();
      raw_out->write("ping", seq, now, now, payload);
    });
    raw_in = p.createReader(kPongTopic, [&](const bus::RawSample& s) { loop->onPong(s.seq); });
    matched = [&] { return raw_out->matchedReaders() > 0 && raw_in->matchedWriters() > 0; };
  }
  Latency r;
  const auto ready = peer.ask(typed ? "pong typed" : "pong raw", kMatchTimeoutS + 2);
  if (ready != "ready" || !waitUntil(matched, kMatchTimeoutS)) {
    r.note = "pong did not match (" + ready.value_or("no reply") + ")";
  } else {
    const Nanos cpu0 = processCpuNs();
    r = loop->run(seconds);
    const Nanos cpu = processCpuNs() - cpu0;
    const auto stopped = peer.ask("stop", 5.0);
    long long peer_cpu = 0;
    if (stopped && std::sscanf(stopped->c_str(), "stopped %lld", &peer_cpu) == 1 && r.all_roundtrips > 0)
      r.cpu_us_per_roundtrip = static_cast<double>(cpu + peer_cpu) * 1e-3 / static_cast<double>(r.all_roundtrips);
    else if (r.note.empty())
      r.note = "pong did not stop cleanly";
    typed_in.reset();
    raw_in.reset();
    return r;
  }
  typed_in.reset();
  raw_in.reset();
  peer.ask("stop", 5.0);
  return r;
}

// burst 1: write() each sample; else writeMany() `burst` samples at a time.
Flood measureFlood(bus::Participant& p, Peer& peer, std::size_t size, double seconds, std::size_t burst) {
  Flood r;
  auto writer = p.createWriter(kFloodTopic);
  const auto ready = peer.ask("sink", kMatchTimeoutS + 2);
  if (ready != "ready" || !waitUntil([&] { return writer->matchedReaders() > 0; }, kMatchTimeoutS)) {
    r.note = "flood subscriber did not match (" + ready.value_or("no reply") + ")";
    peer.ask("end 0", 8.0);
    return r;
  }
  std::vector<std::uint8_t> payload(size);
  for (std::size_t i = 0; i < size; ++i) payload[i] = static_cast<std::uint8_t>(i * 131 + 7);
  const Nanos deadline = steadyNs() + fromSeconds(seconds);
  std::uint64_t seq = 0;
  std::vector<bus::OutSample> samples(burst);
  while (seq < kMaxFloodSamples && steadyNs() < deadline) {
    const Nanos now = wallNs();
    if (burst == 1) {
      if (writer->write("flood", ++seq, now, now, payload)) ++r.sent;
      else ++r.write_failures;
      continue;
    }
    for (auto& o : samples) o = {"flood", ++seq, now, now, payload};
    const std::size_t ok = writer->writeMany(samples);
    r.sent += ok;
    r.write_failures += burst - ok;
  }
  const auto result = peer.ask("end " + std::to_string(r.sent), 8.0);
  std::uint64_t count = 0;
  long long first = 0, last = 0;
  if (!result || std::sscanf(result->c_str(), "result %lu %lld %lld", &count, &first, &last) != 3) {
    r.note = "flood subscriber gave no result (" + result.value_or("no reply") + ")";
    return r;
  }
  r.received = count;
  if (count >= 2 && last > first) {
    r.samples_per_s = static_cast<double>(count - 1) / (static_cast<double>(last - first) * 1e-9);
    r.mbytes_per_s = *r.samples_per_s * static_cast<double>(size) * 1e-6;
  } else {
    r.note = "received " + std::to_string(count) + " sample(s): no rate";
  }
  return r;
}

// ---------------------------------------------------------------- report

struct Row {
  std::size_t size = 0;
  Pair pair{};
  Latency typed, raw;
  Flood flood;        // a write() each
  Flood flood_burst;  // writeMany() of --burst
};

struct Baseline {
  DdsperfLatency latency;
  DdsperfThroughput flood;
};

std::string num(const std::optional<double>& v, int precision = 1) {
  if (!v) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", precision, *v);
  return buf;
}

std::optional<double> ratio(const std::optional<double>& a, const std::optional<double>& b) {
  if (!a || !b || *b <= 0) return std::nullopt;
  return *a / *b;
}

std::string sizeName(std::size_t s) { return std::to_string(s) + " B"; }

void printTables(const std::vector<Row>& rows, const std::map<std::size_t, Baseline>& base, std::size_t burst) {
  std::printf("\nLatency: round trip / 2 in us (p50 / p99), as ddsperf reports it; reliable QoS (ours: keep-last %d;"
              " ddsperf: keep-last 1)\n",
              static_cast<int>(bus::spec(kPingTopic).depth));
  std::printf("%-10s %-16s %20s %20s %20s %9s %9s  %s\n", "size", "pair", "typed p50/p99", "raw p50/p99",
              "ddsperf p50/p99", "typed/dp", "raw/dp", "CPU us/roundtrip typed raw ddsperf");
  for (const auto& r : rows) {
    const auto& b = base.at(r.size).latency;
    std::printf("%-10s %-16s %20s %20s %20s %9s %9s  %s %s %s\n", sizeName(r.size).c_str(), pairName(r.pair).c_str(),
                (num(r.typed.p50_us) + " / " + num(r.typed.p99_us)).c_str(),
                (num(r.raw.p50_us) + " / " + num(r.raw.p99_us)).c_str(),
                (num(b.p50_us) + " / " + num(b.p99_us)).c_str(), num(ratio(r.typed.p50_us, b.p50_us), 2).c_str(),
                num(ratio(r.raw.p50_us, b.p50_us), 2).c_str(), num(r.typed.cpu_us_per_roundtrip, 0).c_str(),
                num(r.raw.cpu_us_per_roundtrip, 0).c_str(), num(b.cpu_us_per_roundtrip, 0).c_str());
  }
  std::printf("\nThroughput: flood received at the subscriber, reliable QoS (both keep-last %d; ours: raw layer),\n"
              "a write() each, and bursts of %zu per writeMany() (ddsperf batches its writes)\n",
              static_cast<int>(bus::spec(kFloodTopic).depth), burst);
  std::printf("%-10s %-16s %14s %14s %10s %16s %14s %10s %9s %9s\n", "size", "pair", "write samp/s", "burst samp/s",
              "burst MB/s", "burst recv/sent", "ddsperf samp/s", "dp MB/s", "write/dp", "burst/dp");
  for (const auto& r : rows) {
    const auto& b = base.at(r.size).flood;
    const std::string delivered = std::to_string(r.flood_burst.received) + "/" + std::to_string(r.flood_burst.sent);
    std::printf("%-10s %-16s %14s %14s %10s %16s %14s %10s %9s %9s\n", sizeName(r.size).c_str(),
                pairName(r.pair).c_str(), num(r.flood.samples_per_s, 0).c_str(),
                num(r.flood_burst.samples_per_s, 0).c_str(), num(r.flood_burst.mbytes_per_s, 1).c_str(),
                delivered.c_str(), num(b.samples_per_s, 0).c_str(), num(b.mbytes_per_s, 1).c_str(),
                num(ratio(r.flood.samples_per_s, b.samples_per_s), 2).c_str(),
                num(ratio(r.flood_burst.samples_per_s, b.samples_per_s), 2).c_str());
  }
  bool notes = false;
  for (const auto& r : rows) {
    for (const auto& [what, note] : {std::pair<const char*, const std::string&>{"typed latency", r.typed.note},
                                     {"raw latency", r.raw.note},
                                     {"flood", r.flood.note},
                                     {"burst flood", r.flood_burst.note}}) {
      if (note.empty()) continue;
      if (!notes) std::printf("\nNotes:\n");
      notes = true;
      std::printf("  %s %s %s: %s\n", sizeName(r.size).c_str(), pairName(r.pair).c_str(), what, note.c_str());
    }
    if (r.typed.lost + r.raw.lost > 0) {
      if (!notes) std::printf("\nNotes:\n");
      notes = true;
      std::printf("  %s %s: %lu typed and %lu raw ping(s) unanswered within 1 s\n", sizeName(r.size).c_str(),
                  pairName(r.pair).c_str(), static_cast<unsigned long>(r.typed.lost),
                  static_cast<unsigned long>(r.raw.lost));
    }
    for (const auto& [what, f] : {std::pair<const char*, const Flood&>{"flood", r.flood}, {"burst flood", r.flood_burst}}) {
      if (f.write_failures == 0) continue;
      if (!notes) std::printf("\nNotes:\n");
      notes = true;
      std::printf("  %s %s %s: %lu write(s) refused (reliable writer blocked past max_blocking_time)\n",
                  sizeName(r.size).c_str(), pairName(r.pair).c_str(), what, static_cast<unsigned long>(f.write_failures));
    }
  }
  for (const auto& [size, b] : base) {
    if (b.latency.mean_times_count_per_s) {
      if (!notes) std::printf("\nNotes:\n");
      notes = true;
      std::printf("  ddsperf %s: mean x cnt = %.2f s per 1 s line (0.5 = its figures are round trip / 2)\n",
                  sizeName(size).c_str(), *b.latency.mean_times_count_per_s);
    }
    for (const std::string* note : {&b.latency.note, &b.flood.note}) {
      if (note->empty()) continue;
      if (!notes) std::printf("\nNotes:\n");
      notes = true;
      std::printf("  ddsperf %s: %s\n", sizeName(size).c_str(), note->c_str());
    }
  }
}

struct TargetCount {
  int missed = 0;  // targets missed or not measured
  int beyond = 0;  // figures beyond --max-ratio or not measured (0 when it is off)
};

TargetCount printTargets(const std::vector<Row>& rows, const std::map<std::size_t, Baseline>& base, double max_ratio) {
  std::printf("\nTargets (issues 2 and 16): Cyclone->Cyclone against ddsperf (and Fast->Cyclone's flood when run)\n");
  TargetCount count;
  auto find = [&](std::size_t size, Vendor from = Vendor::CycloneDds) -> const Row* {
    for (const auto& r : rows)
      if (r.size == size && r.pair.from == from && r.pair.to == Vendor::CycloneDds) return &r;
    return nullptr;
  };
  // bounded: counted against --max-ratio (Cyclone->Cyclone figures only).
  auto check = [&](const std::string& what, std::optional<double> value, bool at_most, double limit, bool bounded = true) {
    const char* verdict = !value ? "NOT MEASURED" : (at_most ? *value <= limit : *value >= limit) ? "PASS" : "FAIL";
    if (std::string(verdict) != "PASS") ++count.missed;
    std::string bound;
    if (max_ratio > 0 && bounded) {
      const bool within = value && (at_most ? *value <= max_ratio : *value >= 1 / max_ratio);
      if (!within) ++count.beyond;
      char buf[64];
      std::snprintf(buf, sizeof buf, "  bound %s %.2fx: %s", at_most ? "<=" : ">=", at_most ? max_ratio : 1 / max_ratio,
                    within ? "within" : "BEYOND");
      bound = buf;
    }
    std::printf("  %-58s %6s (target %s %.2fx)  %s%s\n", what.c_str(), num(value, 2).c_str(), at_most ? "<=" : ">=",
                limit, verdict, bound.c_str());
  };
  struct LatencyTarget {
    std::size_t size;
    double limit;
  };
  for (const LatencyTarget t : {LatencyTarget{921600, 1.25}, LatencyTarget{100, 1.5}}) {
    const Row* r = find(t.size);
    const auto b = base.count(t.size) ? base.at(t.size).latency.p50_us : std::nullopt;
    check("p50 latency " + sizeName(t.size) + ", raw layer (the backend) / ddsperf",
          r ? ratio(r->raw.p50_us, b) : std::nullopt, true, t.limit);
    check("p50 latency " + sizeName(t.size) + ", typed (protobuf, what nodes get) / ddsperf",
          r ? ratio(r->typed.p50_us, b) : std::nullopt, true, t.limit);
  }
  for (const std::size_t size : {std::size_t{100}, std::size_t{102400}}) {
    const auto b = base.count(size) ? base.at(size).flood.samples_per_s : std::nullopt;
    const Row* r = find(size);
    check("throughput " + sizeName(size) + ", raw flood in bursts / ddsperf",
          r ? ratio(r->flood_burst.samples_per_s, b) : std::nullopt, false, 0.8);
    if (const Row* f = find(size, Vendor::FastDds))
      check("throughput " + sizeName(size) + ", Fast->Cyclone flood in bursts / ddsperf",
            ratio(f->flood_burst.samples_per_s, b), false, 0.5, false);
  }
  return count;
}

int runBenchmark(const Options& o) {
  installChildReaper();
  spdlog::set_level(spdlog::level::err);  // refused flood writes are counted, not logged one by one
  const std::string partition = "bench-bus-" + std::to_string(::getpid());
  DdsperfSetup dp;
  dp.uri = std::string("file://") + PANOPTES_CYCLONEDDS_LOOPBACK_XML;
  dp.domain = o.domain;
  const bool have_ddsperf = o.ddsperf && ::access(dp.exe.c_str(), X_OK) == 0;

  std::printf("bench_bus: Panoptes bus vs Cyclone DDS ddsperf, %.2f s per measurement, domain %u, partition %s\n",
              o.seconds, o.domain, partition.c_str());
  std::printf("  This machine is shared and noisy (2 cores, other builds running): absolute figures are worse\n"
              "  than on a quiet machine; the ratios, taken in the same run, are what to compare.\n"
              "  Latency is ROUND TRIP / 2 for both (ddsperf prints half its round trip); sizes are payload bytes (ours: Envelope\n"
              "  payload; ddsperf: its KS sample incl. 12-byte header). ddsperf runs with CYCLONEDDS_URI=%s\n",
              dp.uri.c_str());
  if (!have_ddsperf)
    std::printf("  ddsperf %s: its columns are n/a (Debian package cyclonedds-tools)\n",
                o.ddsperf ? "not found at /usr/bin/ddsperf" : "disabled by --no-ddsperf");
  std::fflush(stdout);

  std::map<Vendor, std::unique_ptr<bus::Participant>> participants;
  std::vector<Row> rows;
  std::map<std::size_t, Baseline> base;
  int measured = 0;
  for (std::size_t size : o.sizes) {
    Baseline& b = base[size];
    if (have_ddsperf) {
      b.latency = runDdsperfPing(dp, size, o.seconds);
      b.flood = runDdsperfFlood(dp, size, o.seconds, bus::spec(kFloodTopic).depth);
    } else {
      b.latency.note = b.flood.note = "ddsperf not run";
    }
    std::printf("  %-10s ddsperf            rtt/2 p50 %s us, flood %s samples/s\n", sizeName(size).c_str(),
                num(b.latency.p50_us).c_str(), num(b.flood.samples_per_s, 0).c_str());
    std::fflush(stdout);
    for (const Pair& pair : o.pairs) {
      Row row;
      row.size = size;
      row.pair = pair;
      std::string error;
      try {
        auto& part = participants[pair.from];
        if (!part) part = openParticipant(pair.from, o.domain, partition);
        auto peer = Peer::start(pair.to, o, partition, &error);
        if (!peer) {
          row.typed.note = row.raw.note = row.flood.note = row.flood_burst.note = error;
        } else {
          row.typed = measureLatency(*part, *peer, size, o.seconds, true);
          row.raw = measureLatency(*part, *peer, size, o.seconds, false);
          row.flood = measureFlood(*part, *peer, size, o.seconds, 1);
          row.flood_burst = measureFlood(*part, *peer, size, o.seconds, o.burst);
        }
      } catch (const std::exception& e) {
        row.typed.note = row.raw.note = row.flood.note = row.flood_burst.note = e.what();
      }
      if (row.typed.p50_us || row.raw.p50_us || row.flood.samples_per_s) ++measured;
      std::printf("  %-10s %-18s rtt/2 p50 typed %s / raw %s us, flood %s samples/s (bursts of %zu: %s)\n",
                  sizeName(size).c_str(), pairName(pair).c_str(), num(row.typed.p50_us).c_str(),
                  num(row.raw.p50_us).c_str(), num(row.flood.samples_per_s, 0).c_str(), o.burst,
                  num(row.flood_burst.samples_per_s, 0).c_str());
      std::fflush(stdout);
      rows.push_back(std::move(row));
    }
  }
  participants.clear();
  printTables(rows, base, o.burst);
  const auto [missed, beyond] = printTargets(rows, base, o.max_ratio);
  std::fflush(stdout);
  if (measured == 0) {
    std::fprintf(stderr, "bench_bus: nothing could be measured\n");
    return 1;
  }
  if (beyond > 0) {
    std::fprintf(stderr, "bench_bus: %d figure(s) more than %.1f times worse than ddsperf's or not measured (--max-ratio)\n",
                 beyond, o.max_ratio);
    return 1;
  }
  if (o.enforce && missed > 0) {
    std::fprintf(stderr, "bench_bus: %d target(s) missed or not measured (--enforce)\n", missed);
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace panoptes::benchbus

int main(int argc, char** argv) {
  using namespace panoptes::benchbus;
  const auto o = parseArgs(argc, argv);
  if (!o) {
    usage();
    return 2;
  }
  try {
    return o->peer ? runPeer(*o) : runBenchmark(*o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_bus: %s\n", e.what());
    return 1;
  }
}
