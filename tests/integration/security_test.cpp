// DDS-Security on real participants of both vendors, with a site's files
// from deploy/security/provision.sh (openssl): which vendor pairs work
// secured, and what a rogue participant cannot do: one without a
// certificate, and one with a valid certificate of another role.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <memory>
#include <cstdio>
#include <string>
#include <vector>

#include "panoptes/bus/bus.hpp"
#include "support/bus_fixture.hpp"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/temp_dir.hpp"

namespace panoptes {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testing::VendorPair;

// One provisioned site for the whole program (about 2 s of openssl).
const fs::path& provisioned() {
  static testing::TempDir dir("panoptes_security_test");
  static const fs::path out = [] {
    const fs::path site = dir.path / "site.pbtxt";
    testing::Process mk({std::string(BIN_DIR) + "/panoptes_site", "--standard", "--out", site.string()}, {},
                        (dir.path / "site.log").string());
    if (mk.wait(30s) != 0) return fs::path();
    testing::Process p({std::string(SOURCE_DIR) + "/deploy/security/provision.sh", "--site", site.string(), "--out",
                        (dir.path / "security").string(), "--days", "2", "--panoptes", std::string(BIN_DIR) + "/panoptes"},
                       {}, (dir.path / "provision.log").string());
    return p.wait(60s) == 0 ? dir.path / "security" : fs::path();
  }();
  return out;
}

std::string vendor(bus::Vendor v) { return std::string(bus::vendorName(v)); }

// A peer process (tests/support/secure_peer.cpp) and what it printed.
struct Peer {
  std::unique_ptr<testing::Process> proc;
  std::string log;
  // Waits for it and reads "created=1 matched=M published=N received=R".
  struct Result {
    bool created = false;
    int matched = 0;
    long published = 0, received = 0, low = 0;
    std::string line;
  };
  Result result() {
    const auto code = proc->wait(30s);
    Result r;
    r.line = testing::slurp(log);
    if (const auto at = r.line.rfind("created="); at != std::string::npos) {
      r.line = r.line.substr(at);
      while (!r.line.empty() && (r.line.back() == '\n' || r.line.back() == '\r')) r.line.pop_back();
      std::sscanf(r.line.c_str(), "created=1 matched=%d published=%ld received=%ld low=%ld", &r.matched, &r.published,
                  &r.received, &r.low);
      r.created = r.line.rfind("created=1", 0) == 0;
    }
    if (!code || *code != 0) r.line += " (exit " + (code ? std::to_string(*code) : std::string("none: hung")) + ")";
    return r;
  }
};

// `node` "" = no certificate. `publish` 0 = subscribe.
// A rogue's samples are numbered from 1000 (`first_seq`), the genuine from 1.
Peer peer(bus::Vendor v, const std::string& partition, const std::string& node, const std::string& topic, long publish,
          double seconds = 6, long first_seq = 1) {
  static int n = 0;
  Peer p;
  p.log = (provisioned().parent_path() / ("peer-" + std::to_string(n++) + ".log")).string();
  std::vector<std::string> argv = {std::string(BIN_DIR) + "/panoptes_test_peer", "--vendor", vendor(v), "--domain",
                                   std::to_string(testing::testDomain()), "--partition", partition, "--topic", topic,
                                   "--seconds", std::to_string(seconds)};
  if (!node.empty()) argv.insert(argv.end(), {"--identity", (provisioned() / node).string(), "--ca-dir", provisioned().string()});
  if (publish > 0) argv.insert(argv.end(), {"--publish", std::to_string(publish), "--first-seq", std::to_string(first_seq)});
  else argv.push_back("--subscribe");
  p.proc = std::make_unique<testing::Process>(argv, std::vector<std::string>{}, p.log);
  return p;
}

class Secured : public ::testing::TestWithParam<VendorPair> {
 protected:
  void SetUp() override { ASSERT_FALSE(provisioned().empty()) << "deploy/security/provision.sh failed"; }
  static bus::Vendor other(bus::Vendor v) { return v == bus::Vendor::FastDds ? bus::Vendor::CycloneDds : bus::Vendor::FastDds; }
  // Fast DDS 2.9.1 now and then leaves a pair of secured participants
  // unauthenticated for the whole run (docs/dds.md, DDS-Security): the
  // genuine reader matched no writer. Such a run proves nothing about
  // delivery, so it is run once more; what it says of the rogues is still
  // checked. True when the run is to be repeated.
  static bool handshakeLost(bus::Vendor v, int matched, int attempt) {
    if (v != bus::Vendor::FastDds || matched > 0 || attempt > 0) return false;
    std::printf("Fast DDS left the genuine pair unauthenticated (docs/dds.md): once more\n");
    return true;
  }
};

// tracker-cam1 publishes Tracks2D, fusion takes them: the pipeline's own
// hop, both sides authenticated, encrypted, permitted: every one arrives.
TEST_P(Secured, APermittedWriterReachesAPermittedReaderOfTheSameVendor) {
  Peer::Result w, r;
  for (int attempt = 0;; ++attempt) {
    const std::string partition = testing::uniquePartition();
    Peer fusion = peer(GetParam().sub, partition, "fusion", "tracks2d", 0, 8);
    Peer tracker = peer(GetParam().pub, partition, "tracker-cam1", "tracks2d", 20, 7);
    w = tracker.result();
    r = fusion.result();
    std::printf("tracker-cam1: %s\nfusion: %s\n", w.line.c_str(), r.line.c_str());
    if (!handshakeLost(GetParam().pub, w.matched, attempt)) break;
  }
  ASSERT_TRUE(w.created && r.created) << w.line << " / " << r.line;
  EXPECT_EQ(w.matched, 1);
  EXPECT_EQ(r.received, 20) << "every Tracks2D of the secure writer (reliable)";
}

// Fast DDS and Cyclone DDS secured, both directions of the same hop. Measured
// (Debian 12: Fast DDS 2.9.1, Cyclone DDS 0.10.2): Fast DDS -> Cyclone
// delivers, Cyclone -> Fast DDS matches nothing. A site needs every hop in
// both directions' vendors (cameras' statuses and frames, trackers' tracks),
// so a secure site is single-vendor (`panoptes config check` refuses a
// mixed one). Fails when both directions work: the rule can then go.
TEST(MixedSecured, NotBothDirectionsWork) {
  ASSERT_FALSE(provisioned().empty()) << "deploy/security/provision.sh failed";
  long delivered[2] = {0, 0};
  const bus::Vendor vendors[2] = {bus::Vendor::FastDds, bus::Vendor::CycloneDds};
  for (int d = 0; d < 2; ++d) {
    const std::string partition = testing::uniquePartition() + "-" + std::to_string(d);
    Peer fusion = peer(vendors[1 - d], partition, "fusion", "tracks2d", 0, 8);
    Peer tracker = peer(vendors[d], partition, "tracker-cam1", "tracks2d", 20, 7);
    const auto w = tracker.result(), r = fusion.result();
    std::printf("secured %s -> %s: writer %s; reader %s\n", vendor(vendors[d]).c_str(), vendor(vendors[1 - d]).c_str(),
                w.line.c_str(), r.line.c_str());
    ASSERT_TRUE(w.created && r.created) << w.line << " / " << r.line;
    delivered[d] = r.received;
  }
  EXPECT_FALSE(delivered[0] == 20 && delivered[1] == 20)
      << "both directions work secured now: lift the single-vendor rule (docs/dds.md, config check)";
}

// Participants without a certificate, of both vendors, on the same domain
// and partition: what they publish reaches no secure reader, and they read
// nothing of the secure writer.
TEST_P(Secured, AParticipantWithoutACertificateCanNeitherReadNorWrite) {
  const bus::Vendor v = GetParam().pub;
  for (int attempt = 0;; ++attempt) {
    const std::string partition = testing::uniquePartition();
    Peer fusion = peer(v, partition, "fusion", "tracks2d", 0, 8);
    Peer spy = peer(v, partition, "", "tracks2d", 0, 8);
    Peer spy_other = peer(other(v), partition, "", "tracks2d", 0, 8);
    Peer forger = peer(v, partition, "", "tracks2d", 30, 7, 1000);
    Peer forger_other = peer(other(v), partition, "", "tracks2d", 30, 7, 1000);
    Peer tracker = peer(v, partition, "tracker-cam1", "tracks2d", 10, 7);
    const auto genuine = tracker.result(), got = fusion.result();
    const auto s1 = spy.result(), s2 = spy_other.result(), f1 = forger.result(), f2 = forger_other.result();
    std::printf("tracker-cam1: %s\nfusion: %s\nspies: %s / %s\nforgers: %s / %s\n", genuine.line.c_str(),
                got.line.c_str(), s1.line.c_str(), s2.line.c_str(), f1.line.c_str(), f2.line.c_str());
    ASSERT_TRUE(genuine.created && got.created) << genuine.line << " / " << got.line;
    // The rogues hear each other (no security between them), never the tracker.
    EXPECT_EQ(s1.low + s2.low, 0) << "a participant without a certificate read the tracker's tracks";
    EXPECT_GT(s1.received + s2.received, 0) << "the spies heard nothing at all: the check proves nothing";
    if (handshakeLost(v, genuine.matched, attempt)) continue;
    EXPECT_EQ(got.received, 10) << "fusion took only the tracker's 10, none of the forgers' 60";
    EXPECT_EQ(got.low, 10);
    EXPECT_EQ(genuine.matched, 1) << "the secure writer matched only the secure reader";
    break;
  }
}

// A valid certificate of another role: camera-cam2 may publish frames and
// statuses only. Its Targets3D writer is refused by its own permissions (or
// matched by no reader); the alarm node's reader takes only fusion's; and
// its Tracks2D reader is refused or reads nothing.
TEST_P(Secured, ACertificateOfAnotherRoleCannotPublishTargetsNorReadTracks) {
  const bus::Vendor v = GetParam().pub;
  for (int attempt = 0;; ++attempt) {
    const std::string partition = testing::uniquePartition();
    Peer alarm = peer(v, partition, "alarm", "targets3d", 0, 8);
    Peer spy = peer(v, partition, "camera-cam2", "tracks2d", 0, 8);
    Peer forger = peer(v, partition, "camera-cam2", "targets3d", 30, 7, 1000);
    Peer fusion = peer(v, partition, "fusion", "targets3d", 10, 7);
    Peer tracker = peer(v, partition, "tracker-cam1", "tracks2d", 10, 7);
    const auto got = alarm.result(), s = spy.result(), f = forger.result(), genuine = fusion.result();
    tracker.result();
    std::printf("alarm: %s\ncamera-cam2 reading tracks: %s\ncamera-cam2 writing targets: %s\n", got.line.c_str(),
                s.line.c_str(), f.line.c_str());
    ASSERT_TRUE(got.created && genuine.created) << got.line << " / " << genuine.line;
    EXPECT_TRUE(!f.created || f.matched == 0) << f.line;
    EXPECT_TRUE(!s.created || s.received == 0) << s.line;
    if (handshakeLost(v, got.matched, attempt)) continue;
    EXPECT_EQ(got.received, 10) << "only fusion's 10 Targets3D";
    break;
  }
}

// A secured site (dds.security_dir, Fast DDS only) run by the real nodes:
// camera-cam1 and tracker-cam1 join with their identities, a secure
// subscriber with fusion's identity takes the tracker's Tracks2D, a
// participant without a certificate none; a node asked for the other vendor
// refuses to start; `panoptes config check` checks the files.
TEST(SecuredNodes, ACameraAndItsTrackerRunOnASecuredSite) {
  ASSERT_FALSE(provisioned().empty()) << "deploy/security/provision.sh failed";
  const fs::path dir = provisioned().parent_path();
  const fs::path site = dir / "secured-site.pbtxt";
  {
    testing::Process mk({std::string(BIN_DIR) + "/panoptes_site", "--standard", "--out", site.string(), "--start-in", "3"},
                        {}, (dir / "secured-site.log").string());
    ASSERT_EQ(mk.wait(30s), 0);
    std::ofstream(site, std::ios::app) << "\ndds { vendor: \"fastdds\" security_dir: \"security\" }\n";
  }
  auto run = [&](std::vector<std::string> args, const std::string& log) {
    args.insert(args.begin(), std::string(BIN_DIR) + "/" + args.front());
    args.erase(args.begin() + 1);
    return std::make_unique<testing::Process>(args, std::vector<std::string>{}, (dir / log).string());
  };
  // The files are checked.
  auto check = run({"panoptes", "config", "check", site.string()}, "check.log");
  ASSERT_EQ(check->wait(30s), 0) << testing::slurp(dir / "check.log");
  EXPECT_NE(testing::slurp(dir / "check.log").find("DDS-Security for 12 identities (fastdds only)"), std::string::npos)
      << testing::slurp(dir / "check.log");
  // What scripts read to keep a secured site on its vendor (deploy/run-local.sh).
  auto dds = run({"panoptes", "config", "dds", site.string()}, "dds.log");
  ASSERT_EQ(dds->wait(30s), 0) << testing::slurp(dir / "dds.log");
  EXPECT_EQ(testing::slurp(dir / "dds.log"), "fastdds secured\n");
  // Another vendor than the site's: refused, with why.
  auto wrong = run({"camera_node", "--config", site.string(), "--camera", "cam1", "--dds", "cyclonedds"}, "wrong.log");
  EXPECT_EQ(wrong->wait(30s), 2);
  EXPECT_NE(testing::slurp(dir / "wrong.log").find("single-vendor"), std::string::npos) << testing::slurp(dir / "wrong.log");

  const std::string partition = testing::uniquePartition();
  const std::vector<std::string> common = {"--config", site.string(), "--partition", partition, "--domain",
                                           std::to_string(testing::testDomain())};
  std::vector<std::string> cam = {"camera_node", "--camera", "cam1"}, trk = {"tracker_node", "--camera", "cam1"};
  cam.insert(cam.end(), common.begin(), common.end());
  trk.insert(trk.end(), common.begin(), common.end());
  auto camera = run(cam, "camera.log");
  auto tracker = run(trk, "tracker.log");
  Peer fusion = peer(bus::Vendor::FastDds, partition, "fusion", "tracks2d", 0, 12);
  Peer spy = peer(bus::Vendor::FastDds, partition, "", "tracks2d", 0, 12);
  Peer spy_other = peer(bus::Vendor::CycloneDds, partition, "", "tracks2d", 0, 12);
  const auto got = fusion.result(), s1 = spy.result(), s2 = spy_other.result();
  EXPECT_TRUE(camera->running()) << testing::slurp(dir / "camera.log");
  EXPECT_TRUE(tracker->running()) << testing::slurp(dir / "tracker.log");
  camera->signal(SIGTERM);
  tracker->signal(SIGTERM);
  EXPECT_EQ(camera->wait(10s), 0);
  EXPECT_EQ(tracker->wait(10s), 0);
  std::printf("fusion's identity: %s\nno certificate: %s / %s\n", got.line.c_str(), s1.line.c_str(), s2.line.c_str());
  EXPECT_GT(got.received, 60) << "the secured tracker's Tracks2D (15 fps for several seconds); logs in " << dir;
  EXPECT_EQ(s1.received + s2.received, 0);
  EXPECT_NE(testing::slurp(dir / "tracker.log").find("DDS-Security as tracker-cam1"), std::string::npos);

  // A certificate of the wrong node, and one missing: told by name.
  fs::copy_file(provisioned() / "fusion" / "cert.pem", dir / "fusion-cert.pem", fs::copy_options::overwrite_existing);
  fs::copy_file(provisioned() / "camera-cam1" / "cert.pem", provisioned() / "fusion" / "cert.pem",
                fs::copy_options::overwrite_existing);
  fs::rename(provisioned() / "tracker-cam2" / "key.pem", dir / "tracker-cam2-key.pem");
  auto bad = run({"panoptes", "config", "check", site.string()}, "check-bad.log");
  EXPECT_EQ(bad->wait(30s), 1);
  const std::string out = testing::slurp(dir / "check-bad.log");
  fs::copy_file(dir / "fusion-cert.pem", provisioned() / "fusion" / "cert.pem", fs::copy_options::overwrite_existing);
  fs::rename(dir / "tracker-cam2-key.pem", provisioned() / "tracker-cam2" / "key.pem");
  EXPECT_NE(out.find("fusion/cert.pem: is for 'camera-cam1', not 'fusion'"), std::string::npos) << out;
  EXPECT_NE(out.find("tracker-cam2/key.pem: missing"), std::string::npos) << out;
}

// A secure site is single-vendor: the two same-vendor pairs (the mixed ones: MixedSecured).
const VendorPair kSameVendor[] = {{bus::Vendor::FastDds, bus::Vendor::FastDds},
                                  {bus::Vendor::CycloneDds, bus::Vendor::CycloneDds}};
INSTANTIATE_TEST_SUITE_P(Vendors, Secured, ::testing::ValuesIn(kSameVendor), testing::pairName);

}  // namespace
}  // namespace panoptes
