// The console_node process on a bus this test writes to (no pipeline):
// acknowledgements reach every console, also one started later and one on
// the other DDS vendor, and outlive the console that wrote them; a camera
// whose picture freezes, then stops, shows frozen then down; bad setups stop
// the node with a clear error; bad requests get a clear answer, never a crash.
#include <gtest/gtest.h>
#include <httplib.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <thread>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

class ConsoleNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("console-node-test-" + std::to_string(getpid()) + "-" +
                                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    partition_ = testing::uniquePartition();
    bus_ = testing::openParticipant(bus::Vendor::CycloneDds, partition_);
  }
  void TearDown() override {
    procs_.clear();
    bus_.reset();
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }

  std::string site(const std::string& console_text) {
    const std::string path = (dir_ / "site.pbtxt").string();
    std::ofstream(path) << "name: \"t\"\nrequire_calibration: false\n"
                        << "cameras { id: \"cam1\" synthetic {} }\ncameras { id: \"cam2\" synthetic {} }\n"
                        << "console {\n  expected_nodes: \"nobody\"\n" << console_text << "}\n";
    return path;
  }
  // The camera's tracker, a real one: the console hears of a camera
  // through its Tracks2D (liveness, a repeated picture).
  testing::Process& tracker(const std::string& site_file, const std::string& camera) {
    procs_.push_back(std::make_unique<testing::Process>(
        std::vector<std::string>{TRACKER_NODE, "--config", site_file, "--camera", camera, "--dds", "cyclonedds",
                                 "--domain", std::to_string(testing::testDomain()), "--partition", partition_},
        std::vector<std::string>{}, (dir_ / ("tracker-" + camera + ".log")).string()));
    return *procs_.back();
  }
  // Port 0: the console takes any free one and says which in its log (port()).
  testing::Process& console(const std::string& site_file, const std::string& id, const std::string& dds, int port = 0) {
    procs_.push_back(std::make_unique<testing::Process>(
        std::vector<std::string>{CONSOLE_NODE, "--config", site_file, "--node-id", id, "--port", std::to_string(port),
                                 "--dds", dds, "--domain", std::to_string(testing::testDomain()), "--partition", partition_},
        std::vector<std::string>{}, (dir_ / (id + ".log")).string()));
    return *procs_.back();
  }
  std::string log(const std::string& id) {
    std::ifstream in(dir_ / (id + ".log"));
    return {std::istreambuf_iterator<char>(in), {}};
  }
  // The port console `id` listens on, once it does (0 when it did not within 15 s).
  int port(const std::string& id) {
    static const std::string kSays = "listening on http://127.0.0.1:";
    int found = 0;
    testing::waitUntil([&] {
      const std::string text = log(id);
      const auto at = text.find(kSays);
      if (at != std::string::npos) found = std::atoi(text.c_str() + at + kSays.size());
      return found > 0;
    }, 15s);
    return found;
  }
  static bool up(int port) {
    return testing::waitUntil([&] { return httplib::Client("127.0.0.1", port).Get("/healthz") != nullptr; }, 15s);
  }
  static std::string get(int port, const std::string& path) {
    auto r = httplib::Client("127.0.0.1", port).Get(path.c_str());
    return r && r->status == 200 ? r->body : std::string();
  }
  static std::string csrf(int port) {
    const std::string s = get(port, "/api/site");
    const auto at = s.find("\"csrf\":\"");
    return at == std::string::npos ? std::string() : s.substr(at + 8, s.find('"', at + 8) - at - 8);
  }

  std::filesystem::path dir_;
  std::string partition_;
  std::unique_ptr<bus::Participant> bus_;
  std::vector<std::unique_ptr<testing::Process>> procs_;
};

msg::Alarm alarmOf(const std::string& id) {
  msg::Alarm a;
  a.set_alarm_id(id);
  a.set_rule_id("r_gate");
  a.set_rule_kind("tripwire");
  a.set_state(msg::RAISED);
  a.set_severity(msg::WARNING);
  a.set_time_ns(wallNs());
  a.set_raised_time_ns(wallNs());
  a.add_target_ids(5);
  a.mutable_evidence()->set_snapshot_jpeg(std::string("\xff\xd8\xff\xe0snapshot", 12));
  return a;
}

bool acknowledgedBy(const std::string& alarms_json, const std::string& user) {
  return alarms_json.find("\"acknowledged\":true") != std::string::npos &&
         alarms_json.find("\"acknowledged_by\":\"" + user + "\"") != std::string::npos;
}

TEST_F(ConsoleNodeTest, AcknowledgementsReachEveryConsoleAndOutliveTheirWriter) {
  const std::string s = site("");
  bus::Publisher<msg::Alarm> alarms(*bus_, bus::Topic::Alarms);
  const std::string id = "r_gate/t5/123";  // alarm ids hold slashes
  alarms.publish(alarmOf(id), id, wallNs());
  auto& ca = console(s, "console-a", "cyclonedds");
  const int a = port("console-a");
  ASSERT_TRUE(up(a)) << log("console-a");
  ASSERT_TRUE(testing::waitUntil([&] { return get(a, "/api/alarms").find(id) != std::string::npos; }, 10s));
  EXPECT_EQ(get(a, "/api/alarms/r_gate%2Ft5%2F123/snapshot.jpg"), std::string("\xff\xd8\xff\xe0snapshot", 12));
  httplib::Client client("127.0.0.1", a);
  const httplib::Headers h = {{"X-Panoptes-Csrf", csrf(a)}};
  auto r = client.Post("/api/alarms/r_gate%2Ft5%2F123/ack", h, R"({"comment":"seen"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  r = client.Post("/api/alarms/r_gate%2Ft5%2F123/comment", h, R"({"comment":"guard on the way"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_TRUE(acknowledgedBy(get(a, "/api/alarms"), "operator"));

  // A console on the other vendor, started afterwards, sees both notes.
  console(s, "console-b", "fastdds");
  const int b = port("console-b");
  ASSERT_TRUE(up(b)) << log("console-b");
  EXPECT_TRUE(testing::waitUntil([&] {
    const std::string j = get(b, "/api/alarms");
    return acknowledgedBy(j, "operator") && j.find("guard on the way") != std::string::npos;
  }, 15s)) << get(b, "/api/alarms");
  // The writer goes; a third console still gets the notes, from console-b.
  ca.signal(SIGTERM);
  EXPECT_EQ(ca.wait(10s), 0);
  console(s, "console-c", "cyclonedds");
  const int c = port("console-c");
  ASSERT_TRUE(up(c)) << log("console-c");
  EXPECT_TRUE(testing::waitUntil([&] { return acknowledgedBy(get(c, "/api/alarms"), "operator"); }, 15s))
      << get(c, "/api/alarms");
}

msg::Frame frameOf(const std::string& cam, std::uint64_t seq, std::uint8_t grey, std::uint32_t noise_seed) {
  msg::Frame f;
  f.set_camera_id(cam);
  f.set_seq(seq);
  f.set_capture_time_ns(wallNs());
  f.set_width(64);
  f.set_height(48);
  f.set_encoding(msg::BGR8);
  std::string data(64 * 48 * 3, static_cast<char>(grey));
  std::mt19937 rng(noise_seed);
  if (noise_seed != 0)
    for (auto& c : data) c = static_cast<char>(grey + static_cast<int>(rng() % 3));
  f.set_data(std::move(data));
  return f;
}

// Camera (this test) -> a real tracker_node -> Tracks2D -> the console,
// which takes no frames of its own until a picture is asked for.
TEST_F(ConsoleNodeTest, AFrozenThenSilentCameraShowsFrozenThenDown) {
  const std::string s = site("  camera_timeout_s: 1\n");
  tracker(s, "cam1");
  console(s, "console", "cyclonedds");
  const int port = this->port("console");
  ASSERT_TRUE(up(port)) << log("console");
  bus::Publisher<msg::Frame> cam1(*bus_, bus::Topic::Frames, "cam1");
  auto health = [&](const std::string& cam) {
    const std::string j = get(port, "/api/health");
    const auto at = j.find("\"id\":\"" + cam + "\"");
    if (at == std::string::npos) return std::string();
    const auto h = j.find("\"health\":\"", at);
    return j.substr(h + 10, j.find('"', h + 10) - h - 10);
  };
  std::uint64_t seq = 0;
  auto send = [&](double seconds, bool frozen) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      ++seq;
      cam1.publish(frameOf("cam1", seq, 80, frozen ? 0 : static_cast<std::uint32_t>(seq)), "cam1", wallNs());
      std::this_thread::sleep_for(66ms);
    }
  };
  send(2.0, false);
  EXPECT_EQ(health("cam1"), "CAMERA_UP");
  EXPECT_EQ(health("cam2"), "CAMERA_DOWN");  // never a frame
  // The picture freezes (the frames go on): frozen after its timeout (1 s).
  send(0.6, true);
  EXPECT_EQ(health("cam1"), "CAMERA_UP");
  send(1.0, true);
  EXPECT_EQ(health("cam1"), "CAMERA_FROZEN");
  const std::string metrics = get(port, "/metrics");
  EXPECT_NE(metrics.find("panoptes_camera_frozen{camera=\"cam1\"} 1"), std::string::npos);
  EXPECT_NE(metrics.find("panoptes_camera_up{camera=\"cam1\"} 0"), std::string::npos);
  // Told through the tracker: the console took none of the frames itself.
  EXPECT_NE(metrics.find("panoptes_console_frames_received_total 0"), std::string::npos) << metrics;
  send(0.5, false);
  EXPECT_EQ(health("cam1"), "CAMERA_UP");
  // A picture of the latest frame, paced and only when asked for: the
  // request subscribes the camera's frames and waits for one.
  const std::uint64_t asked_after = seq;
  std::optional<httplib::Result> got;
  std::thread viewer([&] { got.emplace(httplib::Client("127.0.0.1", port).Get("/api/cameras/cam1/frame.jpg?width=32")); });
  send(1.0, false);
  viewer.join();
  ASSERT_TRUE(got && *got);
  const auto& pic = *got;
  EXPECT_EQ(pic->status, 200);
  EXPECT_EQ(pic->get_header_value("Content-Type"), "image/jpeg");
  const std::uint64_t shown = std::stoull(pic->get_header_value("X-Frame-Seq"));
  EXPECT_GT(shown, asked_after) << "a frame sent after it was asked for";
  EXPECT_LE(shown, seq);
  // Silence: down after its timeout.
  std::this_thread::sleep_for(1300ms);
  EXPECT_EQ(health("cam1"), "CAMERA_DOWN");
}

TEST_F(ConsoleNodeTest, BadRequestsGetAClearAnswer) {
  console(site(""), "console", "cyclonedds");
  const int port = this->port("console");
  ASSERT_TRUE(up(port)) << log("console");
  httplib::Client client("127.0.0.1", port);
  const std::string token = csrf(port);
  ASSERT_FALSE(token.empty());
  const httplib::Headers h = {{"X-Panoptes-Csrf", token}};
  auto status = [](const httplib::Result& r) { return r ? r->status : -1; };
  EXPECT_EQ(status(client.Get("/api/cameras/nope/frame.jpg")), 404);
  EXPECT_EQ(status(client.Get("/api/cameras/cam1/frame.jpg?after=x1")), 400);
  EXPECT_EQ(status(client.Get("/api/cameras/cam1/frame.jpg?width=100000")), 400);
  EXPECT_EQ(status(client.Get("/api/alarms/none/snapshot.jpg")), 404);
  EXPECT_EQ(status(client.Get("/no/such/page")), 404);
  EXPECT_EQ(status(client.Post("/api/alarms/none/ack", "{}", "application/json")), 403);  // no CSRF header
  EXPECT_EQ(status(client.Post("/api/alarms/none/ack", h, "{\"comment\": ", "application/json")), 400);
  EXPECT_EQ(status(client.Post("/api/alarms/none/ack", h, "{\"bogus\": 1}", "application/json")), 400);
  EXPECT_EQ(status(client.Post("/api/alarms/none/ack", h, std::string(100 * 1024, 'x'), "application/json")), 413);
  // Another Host than loopback (a rebinding page) is refused without a login.
  EXPECT_EQ(status(client.Get("/api/site", {{"Host", "evil.example:80"}})), 403);
  // Garbage on the socket: an error for that connection, the console goes on.
  {
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ASSERT_EQ(connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string junk = "\x01\x02 NOT HTTP \xff\xfe\r\n\r\n";
    EXPECT_GT(write(s, junk.data(), junk.size()), 0);
    char buf[256];
    const auto n = read(s, buf, sizeof buf);
    EXPECT_GT(n, 0);
    if (n > 0) {
      EXPECT_EQ(std::string(buf, static_cast<std::size_t>(n)).rfind("HTTP/1.1 400", 0), 0u);
    }
    close(s);
  }
  EXPECT_EQ(status(client.Get("/healthz")), 200);
}

TEST_F(ConsoleNodeTest, BadSetupsStopTheNodeNamingTheProblem) {
  auto run = [&](const std::string& console_text, const std::string& id) {
    auto& p = console(site(console_text), id, "cyclonedds");
    const auto code = p.wait(20s);
    return std::make_pair(code, log(id));
  };
  auto [code, text] = run("  listen_address: \"0.0.0.0\"\n", "open");
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("is not a loopback address: set console.password_file"), std::string::npos) << text;
  std::tie(code, text) = run("  password_file: \"missing.passwd\"\n", "nofile");
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("console.password_file: cannot read"), std::string::npos) << text;
  std::ofstream(dir_ / "bad.passwd") << "ann:$1$ab$e2KlfqG5YBMTjSz7XF.Eu1\n";
  std::tie(code, text) = run("  password_file: \"bad.passwd\"\n", "md5");
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("bad.passwd:1: user 'ann': MD5"), std::string::npos) << text;
  EXPECT_EQ(text.find("e2KlfqG5"), std::string::npos) << "the hash must not be logged";
  std::ofstream(dir_ / "bad.crt") << "not a certificate\n";
  std::tie(code, text) = run("  tls_certificate_file: \"bad.crt\"\n  tls_key_file: \"bad.crt\"\n", "tls");
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("console TLS: cannot use certificate"), std::string::npos) << text;
  // A port in use.
  auto& first = console(site(""), "first", "cyclonedds");
  const int taken = port("first");
  ASSERT_TRUE(up(taken)) << log("first");
  auto& second = console(site(""), "second", "cyclonedds", taken);
  EXPECT_EQ(second.wait(20s), 2);
  EXPECT_NE(log("second").find("cannot listen on 127.0.0.1:" + std::to_string(taken)), std::string::npos) << log("second");
  first.signal(SIGTERM);
  EXPECT_EQ(first.wait(10s), 0);
}

}  // namespace
}  // namespace panoptes
