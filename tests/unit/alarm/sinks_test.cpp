// The sinks against real things on 127.0.0.1: an HTTP server written here
// and cpp-httplib's, a mosquitto broker started (and restarted) here, real
// processes for the command hook, a real full disk (a tmpfs, as root).
#include <arpa/inet.h>
#include <fcntl.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>
#include <sys/resource.h>
#include <csignal>
#include <gtest/gtest.h>
#include <httplib.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <map>
#include <set>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <thread>

#include "support/files.hpp"
#include "support/sink_receivers.hpp"
#include "support/temp_dir.hpp"
#include "sink_test_support.hpp"
#include "panoptes/alarm/sinks.hpp"
#include "panoptes/config/site.pb.h"

extern char** environ;

namespace panoptes::alarm {
namespace {

using testing::Broker;
using testing::freePort;
using testing::kMosquitto;
using Subscriber = testing::MqttSubscriber;
namespace fs = std::filesystem;
using testing::slurp;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

using sink_test::alarm;
using sink_test::scratchDataDir;
using sink_test::sinks;
using sink_test::TempDir;

// Builds the sinks, offers them one alarm, waits until they are idle (up to
// 5 s) and returns every sink's counters.
std::vector<SinkCounters> deliverOne(const std::string& text) {
  auto set = sinks(text);
  if (!set) return {};
  set->publish(alarm("r1/t7/1"));
  EXPECT_TRUE(set->waitIdle(milliseconds(5000)));
  return set->counters();
}

// --- an HTTP server on 127.0.0.1 --------------------------------------------------

struct Reply {
  int status = 200;
  milliseconds delay{0};  // before answering
};

// Serves one connection per reply, in order, then refuses (closes) the rest.
// Every wait is bounded: accept polls every 20 ms, reads give up after 2 s.
class HttpServer {
 public:
  explicit HttpServer(std::vector<Reply> replies) : replies_(std::move(replies)) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const int one = 1;
    setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || listen(fd_, 8) != 0) {
      throw std::runtime_error("cannot listen on 127.0.0.1");
    }
    socklen_t len = sizeof addr;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~HttpServer() {
    stop_ = true;
    thread_.join();
    close(fd_);
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/alarms"; }
  std::vector<std::string> bodies() const {
    std::lock_guard lock(mutex_);
    return bodies_;
  }
  std::vector<std::string> requestLines() const {
    std::lock_guard lock(mutex_);
    return request_lines_;
  }

 private:
  bool waitReadable(int fd, int ms) {
    pollfd p{fd, POLLIN, 0};
    return poll(&p, 1, ms) > 0;
  }

  void serve() {
    std::size_t served = 0;
    while (!stop_ && served < replies_.size()) {
      if (!waitReadable(fd_, 20)) continue;
      const int c = accept(fd_, nullptr, nullptr);
      if (c < 0) continue;
      handle(c, replies_[served++]);
      close(c);
    }
  }

  void handle(int c, const Reply& reply) {
    std::string data;
    std::size_t body_at = std::string::npos;
    std::size_t length = 0;
    const auto give_up = Clock::now() + std::chrono::seconds(2);
    while (Clock::now() < give_up && !stop_) {
      if (body_at != std::string::npos && data.size() >= body_at + length) break;
      if (!waitReadable(c, 20)) continue;
      char buf[4096];
      const ssize_t n = read(c, buf, sizeof buf);
      if (n <= 0) break;
      data.append(buf, static_cast<std::size_t>(n));
      if (body_at == std::string::npos && (body_at = data.find("\r\n\r\n")) != std::string::npos) {
        body_at += 4;
        const auto cl = data.find("Content-Length: ");
        if (cl != std::string::npos) length = std::stoul(data.substr(cl + 16));
      }
    }
    {
      std::lock_guard lock(mutex_);
      request_lines_.push_back(data.substr(0, data.find("\r\n")));
      bodies_.push_back(body_at == std::string::npos ? "" : data.substr(body_at));
    }
    const auto answer_at = Clock::now() + reply.delay;
    while (Clock::now() < answer_at && !stop_) std::this_thread::sleep_for(milliseconds(5));
    const std::string response = "HTTP/1.1 " + std::to_string(reply.status) +
                                 " X\r\nContent-Length: 0\r\nConnection: close\r\n\r\n";
    (void)!write(c, response.data(), response.size());
  }

  std::vector<Reply> replies_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::vector<std::string> bodies_;
  std::vector<std::string> request_lines_;
  std::thread thread_;
};

// --- log, JSON lines, the set -------------------------------------------------------

TEST(SinkLog, WritesOneLineThroughTheInjectedWriter) {
  std::vector<std::string> lines;
  std::mutex m;
  SinkEnvironment env;
  env.log = [&](const msg::Alarm&, const std::string& line) {
    std::lock_guard lock(m);
    lines.push_back(line);
  };
  auto set = sinks(R"(sinks { id: "log" log {} })", env);
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find("RAISED"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("r1/t7/1"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("targets=7"), std::string::npos) << lines[0];
  EXPECT_EQ(set->counters()[0].sent, 1u);
}

TEST(SinkLog, AWriterThatThrowsCountsAsFailed) {
  SinkEnvironment env;
  env.log = [](const msg::Alarm&, const std::string&) { throw std::runtime_error("disk full"); };
  auto set = sinks(R"(sinks { log {} })", env);
  ASSERT_TRUE(set);
  set->publish(alarm("a"));
  set->publish(alarm("b"));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  EXPECT_EQ(set->counters()[0].failed, 2u);
}

// Every line of a JSON-lines file as an alarm; a line that is not one
// fails the test.
std::vector<msg::Alarm> alarmsIn(const fs::path& file) {
  std::vector<msg::Alarm> out;
  std::istringstream lines(slurp(file));
  for (std::string line; std::getline(lines, line);) {
    msg::Alarm back;
    EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(line, &back).ok()) << "not a whole alarm: " << line;
    out.push_back(back);
  }
  return out;
}

TEST(SinkJsonl, AppendsOneParsableLinePerAlarm) {
  TempDir dir;
  const fs::path file = dir.path / "alarms.jsonl";
  SinkEnvironment env;
  env.resolve_path = [&](const std::string& p) { return (dir.path / p).string(); };
  auto set = sinks(R"(sinks { jsonl { path: "alarms.jsonl" } })", env);
  ASSERT_TRUE(set);
  for (int i = 0; i < 3; ++i) set->publish(alarm("r1/t7/" + std::to_string(i)));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  const std::vector<msg::Alarm> back = alarmsIn(file);
  ASSERT_EQ(back.size(), 3u);
  for (std::size_t n = 0; n < back.size(); ++n) {
    EXPECT_EQ(back[n].alarm_id(), "r1/t7/" + std::to_string(n));
    EXPECT_EQ(back[n].raised_time_ns(), 1'765'000'000'000'000'000);
  }
  const auto c = set->counters();
  EXPECT_EQ(c[0].id, "jsonl#0");
  EXPECT_EQ(c[0].kind, "jsonl");
  EXPECT_EQ(c[0].sent, 3u);
}

TEST(SinkJsonl, StartsANewFileWhenTheOldOneIsRotatedAway) {
  TempDir dir;
  const fs::path file = dir.path / "alarms.jsonl";
  auto set = sinks("sinks { jsonl { path: \"" + file.string() + "\" } }");
  ASSERT_TRUE(set);
  set->publish(alarm("first"));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  fs::rename(file, dir.path / "alarms.jsonl.1");
  set->publish(alarm("second"));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  EXPECT_NE(slurp(dir.path / "alarms.jsonl.1").find("\"first\""), std::string::npos);
  const std::string fresh = slurp(file);
  EXPECT_EQ(fresh.find("\"first\""), std::string::npos);
  EXPECT_NE(fresh.find("\"second\""), std::string::npos);
}

// Polls `done` every 10 ms for up to `ms`.
template <class F>
bool eventually(F done, int ms = 3000) {
  for (int i = 0; i < ms / 10; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return done();
}

TEST(SinkJsonl, AWriteThatCannotFinishLeavesNoHalfLineAndIsTriedAgain) {
  // A file size limit just past the first line stands in for a full disk:
  // the second alarm cannot be written whole. The file keeps whole lines
  // only, and the alarm waits in the outbox (a file small enough for the
  // limit) until the limit is lifted, then comes in order.
  TempDir dir;
  const fs::path file = dir.path / "alarms.jsonl";
  auto set = sinks("sinks { jsonl { path: \"" + file.string() + "\" } outbox { retry_s: 0.05 retry_max_s: 0.1 } }");
  ASSERT_TRUE(set);
  set->publish(alarm("first"));
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  const auto size = fs::file_size(file);
  ASSERT_GT(size, 0u);
  struct rlimit old {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit limit = old;
  limit.rlim_cur = size + 20;  // the next line is longer than 20 bytes
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  set->publish(alarm("second"));
  const bool retried = eventually([&] { return set->counters()[0].retries >= 1; });
  const auto cut_size = fs::file_size(file);
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  ASSERT_TRUE(retried);
  EXPECT_EQ(cut_size, size) << "the cut line was not taken back";
  set->publish(alarm("third"));
  ASSERT_TRUE(set->waitIdle(milliseconds(3000)));
  const std::vector<msg::Alarm> back = alarmsIn(file);
  std::vector<std::string> ids;
  for (const auto& a : back) ids.push_back(a.alarm_id());
  EXPECT_EQ(ids, (std::vector<std::string>{"first", "second", "third"}));
  const auto c = set->counters();
  EXPECT_EQ(c[0].sent, 3u);
  EXPECT_EQ(c[0].failed + c[0].dropped, 0u);
}

TEST(SinkSet, ReportsEveryConfigError) {
  config::Site site;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(R"(
    sinks { id: "a" log {} }
    sinks { id: "b" webhook { url: "ftp://x" } }
    sinks { id: "c" command {} }
    sinks { id: "d" }
    sinks { id: "e" mqtt { qos: 3 } }
    sinks { id: "f" jsonl { path: "/nonexistent/dir/alarms.jsonl" } }
    sinks { id: "a" command { argv: "true" } queue_size: 0 })", &site));
  SinkEnvironment env;
  env.data_dir = scratchDataDir();
  auto made = SinkSet::create(site.sinks(), env);
  EXPECT_FALSE(made.ok());
  ASSERT_EQ(made.errors.size(), 8u);
  EXPECT_NE(made.errors[0].find("sinks[0].log"), std::string::npos) << made.errors[0];
  EXPECT_NE(made.errors[1].find("sinks[1].webhook: url"), std::string::npos) << made.errors[1];
  EXPECT_NE(made.errors[2].find("sinks[2].command: argv"), std::string::npos) << made.errors[2];
  EXPECT_NE(made.errors[3].find("sinks[3]: a sink needs"), std::string::npos) << made.errors[3];
  EXPECT_NE(made.errors[4].find("sinks[4].mqtt: qos"), std::string::npos) << made.errors[4];
  EXPECT_NE(made.errors[5].find("sinks[5].jsonl: path"), std::string::npos) << made.errors[5];
  EXPECT_NE(made.errors[6].find("sinks[6].queue_size"), std::string::npos) << made.errors[6];
  EXPECT_NE(made.errors[7].find("duplicate sink id 'a'"), std::string::npos) << made.errors[7];
}

TEST(SinkSet, RuleFilterSendsOnlyTheListedRules) {
  TempDir dir;
  const std::string text = "sinks { jsonl { path: \"" + (dir.path / "a.jsonl").string() +
                           "\" } rules: \"r2\" rules: \"r3\" }";
  auto set = sinks(text);
  ASSERT_TRUE(set);
  set->publish({alarm("1", "r1"), alarm("2", "r2"), alarm("3", "r3"), alarm("4", "r1")});
  ASSERT_TRUE(set->waitIdle(milliseconds(2000)));
  EXPECT_EQ(set->counters()[0].sent, 2u);
  EXPECT_EQ(set->counters()[0].dropped, 0u);
  const std::string content = slurp(dir.path / "a.jsonl");
  EXPECT_EQ(content.find("\"rule_id\":\"r1\""), std::string::npos);
  EXPECT_NE(content.find("\"rule_id\":\"r3\""), std::string::npos);
}

TEST(SinkSet, DestroyingTheSetCancelsDeliveriesInProgress) {
  // A hook that would hang for 30 s (timeout 20 s) and a webhook whose server
  // answers after 3 s (timeout 10 s): destroying the set must not wait for
  // either. libcurl checks for the cancel about once a second while idle.
  HttpServer server({{200, milliseconds(3000)}});
  auto set = sinks("sinks { command { argv: \"sleep\" argv: \"30\" timeout_s: 20 } }"
                   "sinks { webhook { url: \"" + server.url() + "\" timeout_s: 10 retries: 0 } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  set->publish(alarm("r1/t7/2"));  // behind the first: stays in the outbox
  std::this_thread::sleep_for(milliseconds(200));
  const auto t0 = Clock::now();
  set.reset();
  EXPECT_LT(secondsSince(t0), 2.5);  // 1 s libcurl progress period + slack for a busy machine
}

// --- webhook ----------------------------------------------------------------------

TEST(SinkWebhook, PostsTheAlarmAsJson) {
  HttpServer server({{200, milliseconds(0)}});
  auto set = sinks("sinks { webhook { url: \"" + server.url() + "\" } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  ASSERT_EQ(server.bodies().size(), 1u);
  EXPECT_EQ(server.requestLines()[0], "POST /alarms HTTP/1.1");
  msg::Alarm back;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(server.bodies()[0], &back).ok());
  EXPECT_EQ(back.alarm_id(), "r1/t7/1");
  const auto c = set->counters()[0];
  EXPECT_EQ(c.sent, 1u);
  EXPECT_EQ(c.failed, 0u);
  EXPECT_EQ(c.retries, 0u);
}

TEST(SinkWebhook, AServerErrorIsRetriedWithBackoff) {
  HttpServer server({{503, milliseconds(0)}, {500, milliseconds(0)}, {200, milliseconds(0)}});
  const auto t0 = Clock::now();
  const auto c = deliverOne("sinks { webhook { url: \"" + server.url() +
                            "\" } outbox { retry_s: 0.1 } }");
  // Two failures, backoff 0.1 s then 0.2 s: at least 0.3 s.
  EXPECT_GE(secondsSince(t0), 0.3);
  EXPECT_EQ(server.bodies().size(), 3u);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].sent, 1u);
  EXPECT_EQ(c[0].retries, 2u);
}

TEST(SinkWebhook, ARefusedRequestIsNotRetried) {
  HttpServer server({{400, milliseconds(0)}, {200, milliseconds(0)}});
  const auto c = deliverOne("sinks { webhook { url: \"" + server.url() +
                            "\" } outbox { retry_s: 0.05 } }");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].failed, 1u);
  EXPECT_EQ(c[0].retries, 0u);
  EXPECT_EQ(server.bodies().size(), 1u);
}

TEST(SinkWebhook, WhileTheServerIsDownAlarmsWaitOnDiskAndComeAfterARestart) {
  // Nobody listens: the worker tries the oldest alarm again and again, the
  // others wait in the outbox; publish() never waits for the receiver.
  const int port = freePort();
  SinkEnvironment env;
  env.data_dir = scratchDataDir();
  const std::string conf = "sinks { id: \"hook\" webhook { url: \"http://127.0.0.1:" + std::to_string(port) +
                           "/alarms\" timeout_s: 1 } outbox { retry_s: 0.05 retry_max_s: 0.2 } }";
  {
    auto set = sinks(conf, env);
    ASSERT_TRUE(set);
    const auto t0 = Clock::now();
    for (int i = 0; i < 3; ++i) set->publish(alarm("r1/t7/" + std::to_string(i)));
    EXPECT_LT(secondsSince(t0), 0.5);
    ASSERT_TRUE(eventually([&] { return set->counters()[0].retries >= 3; }));
    const auto c = set->counters()[0];
    EXPECT_EQ(c.sent + c.failed + c.dropped, 0u);
    EXPECT_EQ(c.queue_depth, 3u);
    EXPECT_TRUE(c.retrying);
    EXPECT_GT(c.outbox_bytes, 0u);
  }  // the node stops with the three still undelivered
  EXPECT_TRUE(fs::exists(env.data_dir / "outbox" / "hook"));
  // A restart with the receiver up: all three, in order, each with its key.
  httplib::Server server;
  std::mutex m;
  std::vector<std::string> keys;
  server.Post("/alarms", [&](const httplib::Request& req, httplib::Response& res) {
    std::lock_guard lock(m);
    keys.push_back(req.get_header_value("Idempotency-Key"));
    res.status = 200;
  });
  ASSERT_TRUE(server.bind_to_port("127.0.0.1", port));
  std::thread serving([&] { server.listen_after_bind(); });
  auto set = sinks(conf, env);
  ASSERT_TRUE(set);
  EXPECT_TRUE(set->waitIdle(milliseconds(5000)));
  server.stop();
  serving.join();
  EXPECT_EQ(set->counters()[0].replayed, 3u);
  EXPECT_EQ(set->counters()[0].sent, 3u);
  std::lock_guard lock(m);
  EXPECT_EQ(keys, (std::vector<std::string>{"r1/t7/0/RAISED", "r1/t7/1/RAISED", "r1/t7/2/RAISED"}));
}

TEST(SinkWebhook, ASlowServerTimesOutAndDoesNotDelayOtherSinks) {
  // The server answers after 3 s; the webhook gives up after 0.3 s and
  // tries again.
  HttpServer server({{200, milliseconds(3000)}, {200, milliseconds(3000)}});
  TempDir dir;
  auto set = sinks("sinks { webhook { url: \"" + server.url() +
                   "\" timeout_s: 0.3 } outbox { retry_s: 0.05 } }"
                   "sinks { jsonl { path: \"" + (dir.path / "a.jsonl").string() + "\" } }");
  ASSERT_TRUE(set);
  const auto t0 = Clock::now();
  set->publish(alarm("r1/t7/1"));
  // publish() only writes the outboxes: below the webhook's 300 ms timeout
  // (200 ms leaves room for a loaded machine; a blocking publish would
  // take >= 300).
  EXPECT_LT(secondsSince(t0), 0.2);
  // The file sink is done while the webhook is still waiting.
  ASSERT_TRUE(eventually([&] { return set->counters()[1].sent == 1; }, 1000));
  EXPECT_EQ(set->counters()[0].sent + set->counters()[0].failed, 0u);
  ASSERT_TRUE(eventually([&] { return set->counters()[0].retries >= 1; }, 2000));
  const double took = secondsSince(t0);
  // A 0.3 s timeout, well under the server's 3 s.
  EXPECT_GE(took, 0.3);
  EXPECT_LT(took, 2.0);
  EXPECT_EQ(set->counters()[0].sent, 0u);
}

// --- command hook ---------------------------------------------------------------------

TEST(SinkCommand, TheHookGetsTheAlarmJsonOnItsInput) {
  TempDir dir;
  const fs::path out = dir.path / "got.json";
  const auto c = deliverOne("sinks { command { argv: \"/bin/sh\" argv: \"-c\" argv: \"cat > " +
                            out.string() + "\" } }");
  ASSERT_EQ(c.size(), 1u);
  msg::Alarm expected = alarm("r1/t7/1");
  expected.set_idempotency_key("r1/t7/1/RAISED");
  EXPECT_EQ(slurp(out), alarmJson(expected));
  EXPECT_EQ(c[0].sent, 1u);
}

TEST(SinkCommand, AFailingOrMissingHookIsCountedAsFailed) {
  const auto c = deliverOne(R"(sinks { command { argv: "false" } }
                               sinks { command { argv: "/nonexistent/panoptes-hook" } })");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].failed, 1u);
  EXPECT_EQ(c[1].failed, 1u);
}

bool processGone(pid_t pid) {
  // Gone, or a zombie waiting for its new parent to reap it.
  if (kill(pid, 0) != 0) return true;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string pid_s, comm, state;
  stat >> pid_s >> comm >> state;
  return state == "Z";
}

TEST(SinkCommand, AHangingHookIsKilledAtTheTimeoutAndTriedAgain) {
  TempDir dir;
  const fs::path pidfile = dir.path / "pid";
  // The shell starts `sleep 30` in the background (same process group),
  // writes its pid and waits.
  const auto t0 = Clock::now();
  auto set = sinks("sinks { command { argv: \"/bin/sh\" argv: \"-c\" argv: \"sleep 30 & echo $! > " +
                   pidfile.string() + "; wait\" timeout_s: 0.5 } outbox { retry_s: 5 retry_max_s: 5 } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(eventually([&] { return set->counters()[0].retries >= 1; }));
  const double took = secondsSince(t0);
  EXPECT_GE(took, 0.5);
  EXPECT_LT(took, 2.0);  // the timeout plus process start and kill on a busy machine
  EXPECT_EQ(set->counters()[0].failed, 0u);
  const pid_t sleeper = static_cast<pid_t>(std::stol(slurp(pidfile)));
  EXPECT_TRUE(eventually([&] { return processGone(sleeper); }, 1000))
      << "sleep " << sleeper << " outlived the hook's timeout";
}

TEST(SinkCommand, ExitTempFailIsTriedAgain) {
  TempDir dir;
  const fs::path tries = dir.path / "tries";
  // Exits 75 (EX_TEMPFAIL) twice, then 0.
  auto set = sinks("sinks { command { argv: \"/bin/sh\" argv: \"-c\" argv: \"echo x >> " + tries.string() +
                   "; [ $(wc -l < " + tries.string() + ") -ge 3 ] || exit 75\" } outbox { retry_s: 0.05 } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  const auto c = set->counters()[0];
  EXPECT_EQ(c.sent, 1u);
  EXPECT_EQ(c.retries, 2u);
}

TEST(SinkQueue, AFullLogQueueDropsAndCountsInsteadOfBlocking) {
  // The log sink (no outbox): each line takes 0.3 s; the queue holds 2.
  SinkEnvironment env;
  env.log = [](const msg::Alarm&, const std::string&) { std::this_thread::sleep_for(milliseconds(300)); };
  auto set = sinks(R"(sinks { log {} queue_size: 2 })", env);
  ASSERT_TRUE(set);
  const auto t0 = Clock::now();
  for (int i = 0; i < 10; ++i) set->publish(alarm("r1/t7/" + std::to_string(i)));
  // 10 enqueues take well under one 0.3 s delivery (a blocking publish
  // would take about 3 s); 0.25 s leaves room for a loaded machine and still
  // means at most one delivery was in flight, which the counts below rely on.
  EXPECT_LT(secondsSince(t0), 0.25);
  const auto c = set->counters()[0];
  // 2 queued, at most 1 taken by the worker already, the rest dropped.
  EXPECT_GE(c.dropped, 7u);
  EXPECT_LE(c.dropped, 8u);
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  const auto done = set->counters()[0];
  EXPECT_EQ(done.sent + done.dropped, 10u);
  EXPECT_EQ(done.queue_depth, 0u);
}

// --- MQTT -------------------------------------------------------------------------------

TEST(SinkMqtt, PublishesEachAlarmOnItsRuleTopic) {
  if (!fs::exists(kMosquitto)) GTEST_SKIP() << kMosquitto << " missing (Debian package mosquitto)";
  TempDir dir;
  const int port = freePort();
  Broker broker(dir.path, port);
  ASSERT_TRUE(broker.waitListening()) << slurp(dir.path / "mosquitto.log");
  Subscriber sub(port, "site/alarms/#");
  ASSERT_TRUE(sub.waitSubscribed());
  auto set = sinks("sinks { mqtt { port: " + std::to_string(port) +
                   " topic_prefix: \"site/alarms\" qos: 1 } }");
  ASSERT_TRUE(set);
  set->publish({alarm("r1/t7/1", "r1"), alarm("door/t3/2", "door")});
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  EXPECT_EQ(set->counters()[0].sent, 2u);
  auto got = sub.waitFor(3);  // "online" on site/alarms/status, then the two
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0], std::make_pair(std::string("site/alarms/status"), std::string("online")));
  EXPECT_EQ(got[1].first, "site/alarms/r1");
  EXPECT_EQ(got[2].first, "site/alarms/door");
  msg::Alarm back;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(got[2].second, &back).ok());
  EXPECT_EQ(back.alarm_id(), "door/t3/2");
  EXPECT_EQ(back.idempotency_key(), "door/t3/2/RAISED");
}

TEST(SinkMqtt, ABrokerThatIsDownHoldsTheAlarmUntilItComes) {
  if (!fs::exists(kMosquitto)) GTEST_SKIP() << kMosquitto << " missing (Debian package mosquitto)";
  TempDir dir;
  const int port = freePort();
  auto set = sinks("sinks { mqtt { port: " + std::to_string(port) +
                   " topic_prefix: \"p\" timeout_s: 0.5 } outbox { retry_s: 0.1 retry_max_s: 10 } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(eventually([&] { return set->counters()[0].retries >= 1; }));
  EXPECT_EQ(set->counters()[0].failed, 0u);
  // Now the broker comes up; the sink's network thread reconnects (backoff
  // 0.5 s doubling, at most 10 s) and the connection wakes the worker, so
  // the waiting alarm goes out without waiting for the worker's backoff.
  Broker broker(dir.path, port);
  ASSERT_TRUE(broker.waitListening());
  Subscriber sub(port, "p/#");
  ASSERT_TRUE(sub.waitSubscribed());
  EXPECT_TRUE(set->waitIdle(milliseconds(15000)));
  EXPECT_EQ(set->counters()[0].sent, 1u);
  EXPECT_FALSE(sub.waitFor(1).empty());
}

// What a subscriber of site/status sees on a fresh broker while `hold`
// holds an MQTT sink (prefix "site") on it and lets it go; `hold` gets the
// port and returns once the sink is gone. A sink says "online" first, then
// "offline", by itself or as its will.
void expectOnlineThenOffline(const std::function<void(int port, Subscriber& sub)>& hold) {
  TempDir dir;
  const int port = freePort();
  Broker broker(dir.path, port);
  ASSERT_TRUE(broker.waitListening());
  Subscriber sub(port, "site/status");
  ASSERT_TRUE(sub.waitSubscribed());
  hold(port, sub);
  const auto got = sub.waitFor(2);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], std::make_pair(std::string("site/status"), std::string("online")));
  EXPECT_EQ(got[1], std::make_pair(std::string("site/status"), std::string("offline")));
}

std::string statusSinkConfig(int port) {
  return "sinks { id: \"mq\" mqtt { port: " + std::to_string(port) + " topic_prefix: \"site\" } }";
}

TEST(SinkMqtt, TheStatusTopicSaysOnlineThenOfflineAtACleanStop) {
  if (!fs::exists(kMosquitto)) GTEST_SKIP() << kMosquitto << " missing (Debian package mosquitto)";
  expectOnlineThenOffline([](int port, Subscriber& sub) {
    auto set = sinks(statusSinkConfig(port));
    ASSERT_TRUE(set);
    sub.waitFor(1);
  });  // a clean stop says offline itself
}

TEST(SinkMqtt, AKilledNodeLeavesOfflineThroughTheLastWill) {
  if (!fs::exists(kMosquitto)) GTEST_SKIP() << kMosquitto << " missing (Debian package mosquitto)";
  // A child process holds the sink and is killed (SIGKILL: no DISCONNECT,
  // no "offline" of its own); the broker publishes the will.
  expectOnlineThenOffline([](int port, Subscriber& sub) {
    const fs::path data = scratchDataDir();
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      config::Site site;
      google::protobuf::TextFormat::ParseFromString(statusSinkConfig(port), &site);
      SinkEnvironment env;
      env.data_dir = data;
      auto made = SinkSet::create(site.sinks(), env);
      for (;;) pause();  // until killed
    }
    sub.waitFor(1);
    kill(child, SIGKILL);
    waitpid(child, nullptr, 0);
  });
}

// --- outages: every alarm arrives, in order per alarm, duplicates with one key ---

// Alarm `n` of the outage tests: alarms a0..a4, each RAISED, UPDATED, CLEARED.
msg::Alarm outageAlarm(int n) {
  msg::Alarm a = alarm("a" + std::to_string(n % 5), "r1");
  a.set_state(n / 5 == 0 ? msg::RAISED : n / 5 == 1 ? msg::UPDATED : msg::CLEARED);
  if (a.state() == msg::UPDATED) a.set_update_count(1);
  return a;
}

// Every alarm of the 15 came, and per alarm the states in order (after
// dropping repeats of a key, which must be the same alarm state).
void expectAllInOrder(const std::vector<msg::Alarm>& got, const std::string& where) {
  std::map<std::string, std::vector<msg::AlarmState>> states;
  std::map<std::string, msg::AlarmState> by_key;
  for (const auto& a : got) {
    ASSERT_FALSE(a.idempotency_key().empty()) << where;
    const auto [it, fresh] = by_key.emplace(a.idempotency_key(), a.state());
    if (!fresh) {
      EXPECT_EQ(it->second, a.state()) << where << ": key " << a.idempotency_key() << " on two states";
      continue;
    }
    states[a.alarm_id()].push_back(a.state());
  }
  ASSERT_EQ(states.size(), 5u) << where;
  for (const auto& [id, s] : states) {
    EXPECT_EQ(s, (std::vector<msg::AlarmState>{msg::RAISED, msg::UPDATED, msg::CLEARED})) << where << ": " << id;
  }
}

TEST(SinkOutage, EveryAlarmReachesMqttAcrossABrokerRestart) {
  if (!fs::exists(kMosquitto)) GTEST_SKIP() << kMosquitto << " missing (Debian package mosquitto)";
  TempDir dir;
  const int port = freePort();
  auto broker = std::make_unique<Broker>(dir.path, port, true);
  ASSERT_TRUE(broker->waitListening());
  Subscriber sub(port, "site/alarms/#", "outage-subscriber");
  ASSERT_TRUE(sub.waitSubscribed());
  auto set = sinks("sinks { id: \"mq\" mqtt { port: " + std::to_string(port) +
                   " topic_prefix: \"site/alarms\" timeout_s: 0.5 } outbox { retry_s: 0.1 retry_max_s: 1 } }");
  ASSERT_TRUE(set);
  for (int n = 0; n < 5; ++n) set->publish(outageAlarm(n));  // RAISED, broker up
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  broker.reset();  // SIGTERM: the broker saves its sessions and stops
  const auto down = Clock::now();
  for (int n = 5; n < 15; ++n) {  // UPDATED and CLEARED while it is down, for 3 s
    set->publish(outageAlarm(n));
    std::this_thread::sleep_for(milliseconds(300));
  }
  EXPECT_EQ(set->counters()[0].sent, 5u);
  EXPECT_GE(set->counters()[0].queue_depth, 9u);
  EXPECT_TRUE(set->counters()[0].retrying);
  broker = std::make_unique<Broker>(dir.path, port, true);
  ASSERT_TRUE(broker->waitListening());
  const auto up = Clock::now();
  ASSERT_TRUE(set->waitIdle(milliseconds(15000)));
  const double resumed_s = secondsSince(up);
  std::set<std::string> ids{"a0", "a1", "a2", "a3", "a4"};
  const auto got = sub.alarmsFor("site/alarms/", ids, 10);
  std::size_t cleared = 0;
  for (const auto& a : got) cleared += a.state() == msg::CLEARED;
  for (int i = 0; i < 200 && cleared < 5; ++i) {  // the subscriber's own reconnect may lag
    std::this_thread::sleep_for(milliseconds(50));
    cleared = 0;
    for (const auto& a : sub.alarmsFor("site/alarms/", ids, 0)) cleared += a.state() == msg::CLEARED;
  }
  expectAllInOrder(sub.alarmsFor("site/alarms/", ids, 0), "mqtt");
  if (HasFailure()) std::printf("mosquitto.log:\n%s\n", slurp(dir.path / "mosquitto.log").c_str());
  const auto c = set->counters()[0];
  EXPECT_GE(c.sent, 15u);
  EXPECT_EQ(c.failed + c.dropped + c.expired, 0u);
  std::printf("[ measured ] mqtt: broker down %.1f s, 15 alarms, %zu messages at the subscriber, %llu retries, "
              "outbox drained %.2f s after the broker was back\n",
              std::chrono::duration<double>(up - down).count(), sub.alarmsFor("site/alarms/", ids, 0).size(),
              static_cast<unsigned long long>(c.retries), resumed_s);
}

TEST(SinkOutage, EveryAlarmReachesTheWebhookAcrossAnOutage) {
  testing::WebhookReceiver receiver;
  ASSERT_TRUE(receiver.up());
  auto set = sinks("sinks { id: \"hook\" webhook { url: \"" + receiver.url() +
                   "\" timeout_s: 0.5 } outbox { retry_s: 0.1 retry_max_s: 0.8 } }");
  ASSERT_TRUE(set);
  for (int n = 0; n < 5; ++n) set->publish(outageAlarm(n));
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  receiver.down();
  const auto down = Clock::now();
  const auto t0 = Clock::now();
  for (int n = 5; n < 15; ++n) {
    set->publish(outageAlarm(n));
    std::this_thread::sleep_for(milliseconds(300));
  }
  const double publish_s = secondsSince(t0);
  EXPECT_TRUE(set->counters()[0].retrying);
  ASSERT_TRUE(receiver.up());
  const auto back = Clock::now();
  const bool idle = set->waitIdle(milliseconds(10000));
  const double drained_s = secondsSince(back);
  receiver.down();
  ASSERT_TRUE(idle);
  std::vector<msg::Alarm> got;
  for (const auto& r : receiver.requests()) {
    msg::Alarm x;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(r.body, &x).ok()) << r.body;
    EXPECT_EQ(r.idempotency_key, x.idempotency_key());
    got.push_back(x);
  }
  expectAllInOrder(got, "webhook");
  const auto c = set->counters()[0];
  EXPECT_EQ(c.sent, 15u);
  EXPECT_EQ(c.failed + c.dropped + c.expired, 0u);
  // publish() never waited for the receiver: 10 x 300 ms of sleeping plus
  // the outbox's syncs.
  EXPECT_LT(publish_s, 4.5);
  // The retry ceiling (0.8 s) bounds the wait after the receiver is back.
  EXPECT_LT(drained_s, 3.0);
  std::printf("[ measured ] webhook: down %.1f s, 15 alarms, %zu requests, %llu retries, "
              "drained %.2f s after the receiver was back\n",
              std::chrono::duration<double>(back - down).count(), got.size(),
              static_cast<unsigned long long>(c.retries), drained_s);
}

TEST(SinkOutage, AFullDiskUnderTheOutboxIsALoggedCountedDrop) {
  if (geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root";
  TempDir dir;
  const fs::path mnt = dir.path / "small";
  fs::create_directories(mnt);
  // 64 KiB: a few alarms fit, then the disk is full.
  if (std::system(("mount -t tmpfs -o size=64k panoptes-test " + mnt.string() + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs here (a container without CAP_SYS_ADMIN?)";
  }
  struct Unmount {
    fs::path p;
    ~Unmount() { (void)!std::system(("umount -l " + p.string()).c_str()); }
  } unmount{mnt};
  std::vector<std::string> problems;
  std::mutex m;
  SinkEnvironment env;
  env.data_dir = mnt;
  env.problem = [&](const std::string& line) {
    std::lock_guard lock(m);
    problems.push_back(line);
  };
  // A receiver that is down, so every alarm stays in the outbox.
  auto set = sinks("sinks { id: \"hook\" webhook { url: \"http://127.0.0.1:" + std::to_string(freePort()) +
                   "/x\" timeout_s: 0.2 } outbox { retry_s: 0.2 } }", env);
  ASSERT_TRUE(set);
  msg::Alarm big = alarm("big");
  big.mutable_evidence()->set_snapshot_jpeg(std::string(6000, 'j'));  // about 6 KiB per record
  const auto t0 = Clock::now();
  for (int i = 0; i < 20; ++i) {
    big.set_alarm_id("big" + std::to_string(i));
    set->publish(big);
  }
  EXPECT_LT(secondsSince(t0), 2.0) << "a full disk must not stall publish()";
  const auto c = set->counters()[0];
  EXPECT_GT(c.dropped, 0u);
  EXPECT_GT(c.queue_depth, 0u);
  EXPECT_EQ(c.dropped + c.queue_depth, 20u);
  std::lock_guard lock(m);
  bool said = false;
  for (const auto& p : problems) said |= p.find("No space left on device") != std::string::npos;
  EXPECT_TRUE(said) << "no log line names the full disk";
  std::printf("[ measured ] full disk (64 KiB tmpfs): %zu of 20 alarms on disk, %llu dropped and counted\n",
              c.queue_depth, static_cast<unsigned long long>(c.dropped));
}

}  // namespace
}  // namespace panoptes::alarm
