// The sinks' security against real receivers on 127.0.0.1: a webhook over
// HTTPS (the server verified; mutual TLS), its Authorization header and
// HMAC signature from secret files; a mosquitto broker with a TLS listener
// and logins; the command hook's clean environment and file descriptors.
// The certificates are made for each test with the openssl command.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "panoptes/alarm/sinks.hpp"
#include "sink_test_support.hpp"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/sink_receivers.hpp"
#include "support/test_pki.hpp"

namespace panoptes::alarm {
namespace {

namespace fs = std::filesystem;
using sink_test::alarm;
using sink_test::makeSinks;
using sink_test::sinks;
using sink_test::TempDir;
using std::chrono::milliseconds;
using testing::slurp;

// A secret file as an operator should leave it: the owner's only.
fs::path secretFile(const fs::path& dir, const std::string& name, const std::string& text, fs::perms mode = fs::perms::owner_read | fs::perms::owner_write) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  fs::permissions(p, mode);
  return p;
}

testing::TestPki pki(const fs::path& dir) {
  auto p = testing::makeTestPki(dir);
  EXPECT_TRUE(p.ok) << "openssl failed; see " << p.log << ".*";
  return p;
}

// Known answer, computed apart from this code (Python's hmac module):
// HMAC-SHA256("k3y", "1765000000." + body).
TEST(WebhookSignature, IsTheHmacOfTimestampDotBody) {
  EXPECT_EQ(webhookSignature("k3y", "1765000000", R"({"alarmId":"r1/t7/1"})"),
            "sha256=db02e737f9f90d4268998bc34f14bc503d85583b1c602e417c684a070fafef16");
  EXPECT_NE(webhookSignature("k3y", "1765000001", R"({"alarmId":"r1/t7/1"})"),
            webhookSignature("k3y", "1765000000", R"({"alarmId":"r1/t7/1"})"));
}

TEST(SinkWebhookTls, PostsOverHttpsWithTheAuthHeaderAndASignatureFromSecretFiles) {
  TempDir dir;
  const auto p = pki(dir.path);
  ASSERT_TRUE(p.ok);
  testing::WebhookReceiver rx(0, {p.server_cert.string(), p.server_key.string(), ""});
  ASSERT_TRUE(rx.up());
  const auto token = secretFile(dir.path, "token", "Bearer s3cret-token\n");
  const auto key = secretFile(dir.path, "hmac", "k3y\n");
  const auto made = makeSinks("sinks { webhook { url: \"" + rx.url() + "\" tls { ca_file: \"" + p.ca.string() +
                              "\" } auth_header_file: \"" + token.string() + "\" hmac_secret_file: \"" + key.string() +
                              "\" } }");
  ASSERT_TRUE(made.ok()) << (made.errors.empty() ? "" : made.errors[0]);
  EXPECT_TRUE(made.warnings.empty()) << made.warnings[0];
  made.sinks->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(made.sinks->waitIdle(milliseconds(10000)));
  EXPECT_EQ(made.sinks->counters()[0].sent, 1u);
  const auto got = rx.requests();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].authorization, "Bearer s3cret-token");
  EXPECT_EQ(got[0].idempotency_key, "r1/t7/1/RAISED");
  ASSERT_FALSE(got[0].timestamp.empty());
  EXPECT_LT(std::abs(std::atoll(got[0].timestamp.c_str()) - static_cast<long long>(std::time(nullptr))), 60);
  // The receiver checks it as docs/security.md says: HMAC of timestamp.body.
  EXPECT_EQ(got[0].signature, webhookSignature("k3y", got[0].timestamp, got[0].body));
  EXPECT_NE(got[0].signature, webhookSignature("other", got[0].timestamp, got[0].body));
}

TEST(SinkWebhookTls, AServerTheCaDidNotSignGetsNothing) {
  TempDir dir;
  const auto p = pki(dir.path);
  ASSERT_TRUE(p.ok);
  testing::WebhookReceiver rx(0, {p.server_cert.string(), p.server_key.string(), ""});
  ASSERT_TRUE(rx.up());
  // Trusting another CA only, and trusting the system's (which never signed
  // a test certificate): both refuse the server, deliver nothing, retry.
  for (const std::string& tls : {"tls { ca_file: \"" + p.other_ca.string() + "\" }", std::string("tls { }")}) {
    auto set = sinks("sinks { webhook { url: \"" + rx.url() + "\" timeout_s: 1 " + tls +
                     " } outbox { retry_s: 0.2 retry_max_s: 0.2 } }");
    ASSERT_TRUE(set);
    set->publish(alarm("r1/t7/1"));
    EXPECT_FALSE(set->waitIdle(milliseconds(1500))) << tls << ": delivered to an unverified server";
    const auto c = set->counters()[0];
    EXPECT_EQ(c.sent, 0u) << tls;
    EXPECT_GT(c.retries, 0u) << tls;
  }
  EXPECT_TRUE(rx.requests().empty());
}

TEST(SinkWebhookTls, MutualTlsNeedsTheClientCertificate) {
  TempDir dir;
  const auto p = pki(dir.path);
  ASSERT_TRUE(p.ok);
  testing::WebhookReceiver rx(0, {p.server_cert.string(), p.server_key.string(), p.ca.string()});
  ASSERT_TRUE(rx.up());
  const std::string base = "sinks { webhook { url: \"" + rx.url() + "\" timeout_s: 1 tls { ca_file: \"" + p.ca.string() + "\"";
  {
    auto set = sinks(base + " } } outbox { retry_s: 0.2 retry_max_s: 0.2 } }");
    ASSERT_TRUE(set);
    set->publish(alarm("r1/t7/1"));
    EXPECT_FALSE(set->waitIdle(milliseconds(1500)));
    EXPECT_EQ(set->counters()[0].sent, 0u);
  }
  EXPECT_TRUE(rx.requests().empty());
  auto set = sinks(base + " certificate_file: \"" + p.client_cert.string() + "\" key_file: \"" + p.client_key.string() +
                   "\" } } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/2"));
  ASSERT_TRUE(set->waitIdle(milliseconds(10000)));
  const auto got = rx.requests();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].client_certificate);
}

TEST(SinkSecrets, AMissingEmptyOrSharedSecretFileIsToldWithItsFieldAndPath) {
  TempDir dir;
  const auto empty = secretFile(dir.path, "empty", "\n");
  const auto shared = secretFile(dir.path, "shared", "Bearer x\n", fs::perms::owner_read | fs::perms::group_read |
                                                                        fs::perms::others_read);
  const auto two = secretFile(dir.path, "two", "line one\nline two\n");
  const std::string url = "url: \"https://127.0.0.1:9/alarms\"";
  auto errorOf = [&](const std::string& sink) {
    const auto made = makeSinks("sinks { " + sink + " }");
    return made.errors.empty() ? std::string() : made.errors[0];
  };
  EXPECT_EQ(errorOf("webhook { " + url + " auth_header_file: \"" + (dir.path / "none").string() + "\" }"),
            "sinks[0].webhook: auth_header_file: cannot read '" + (dir.path / "none").string() + "': No such file or directory");
  EXPECT_EQ(errorOf("webhook { " + url + " hmac_secret_file: \"" + empty.string() + "\" }"),
            "sinks[0].webhook: hmac_secret_file: '" + empty.string() + "' is empty");
  EXPECT_EQ(errorOf("mqtt { username: \"u\" password_file: \"" + two.string() + "\" }"),
            "sinks[0].mqtt: password_file: '" + two.string() + "' holds more than one line or a control character");
  EXPECT_EQ(errorOf("mqtt { username: \"u\" }"), "sinks[0].mqtt: username: needs a password_file");
  EXPECT_EQ(errorOf("webhook { url: \"http://127.0.0.1:9/a\" tls { } }"), "sinks[0].webhook: tls: only for an https:// url");
  EXPECT_EQ(errorOf("webhook { " + url + " tls { ca_file: \"" + (dir.path / "no-ca.pem").string() + "\" } }"),
            "sinks[0].webhook: tls.ca_file: cannot read '" + (dir.path / "no-ca.pem").string() + "'");
  const auto made = makeSinks("sinks { webhook { " + url + " auth_header_file: \"" + shared.string() + "\" } }");
  ASSERT_TRUE(made.ok());
  ASSERT_EQ(made.warnings.size(), 1u);
  EXPECT_EQ(made.warnings[0], "sinks[0].webhook.auth_header_file: '" + shared.string() +
                                  "' may be read by other users than its owner (chmod 600 it)");
}

// A broker with a TLS listener (the test CA's server certificate) that
// takes only the users of its password file.
struct SecureBroker {
  TempDir dir;
  testing::TestPki p = pki(dir.path);
  int port = testing::freePort();
  fs::path passwd = dir.path / "passwd";
  std::unique_ptr<testing::Broker> broker;
  bool start() {
    if (!p.ok || !fs::exists(testing::kMosquitto)) return false;
    testing::Process mk({"/usr/bin/mosquitto_passwd", "-b", "-c", passwd.string(), "alarm-node", "pa55-word"}, {},
                        (dir.path / "passwd.log").string());
    if (mk.wait(std::chrono::seconds(10)) != 0) return false;
    // mosquitto drops root for its own user: it must read these.
    for (const auto& f : {passwd, p.server_key}) fs::permissions(f, fs::perms::all, fs::perm_options::add);
    broker = std::make_unique<testing::Broker>(dir.path, port, false,
                                               testing::BrokerSecurity{p.ca, p.server_cert, p.server_key, passwd, false});
    return broker->waitListening();
  }
  std::string sink(const std::string& password_file) const {
    return "sinks { mqtt { host: \"localhost\" port: " + std::to_string(port) + " topic_prefix: \"site/alarms\" tls { ca_file: \"" +
           p.ca.string() + "\" } username: \"alarm-node\" password_file: \"" + password_file + "\" } outbox { retry_s: 0.2 retry_max_s: 0.5 } }";
  }
};

TEST(SinkMqttTls, DeliversOverTlsWithItsLoginAndIsRefusedWithAWrongPassword) {
  SecureBroker b;
  if (!fs::exists(testing::kMosquitto)) GTEST_SKIP() << testing::kMosquitto << " missing (Debian package mosquitto)";
  ASSERT_TRUE(b.start()) << slurp(b.dir.path / "mosquitto.log");
  testing::MqttSubscriber sub(b.port, "site/alarms/#", "", {b.p.ca.string(), "", "", "alarm-node", "pa55-word"});
  ASSERT_TRUE(sub.waitSubscribed()) << "the test's own subscriber could not log in; " << slurp(b.dir.path / "mosquitto.log");
  {
    std::mutex m;
    std::vector<std::string> problems;
    SinkEnvironment env;
    env.problem = [&](const std::string& s) {
      std::lock_guard lock(m);
      problems.push_back(s);
    };
    auto set = sinks(b.sink(secretFile(b.dir.path, "wrong", "not-it\n").string()), env);
    ASSERT_TRUE(set);
    set->publish(alarm("r1/t7/1"));
    EXPECT_FALSE(set->waitIdle(milliseconds(2000)));
    EXPECT_EQ(set->counters()[0].sent, 0u);
    std::lock_guard lock(m);
    ASSERT_FALSE(problems.empty());
    EXPECT_NE(problems[0].find("the broker refused the connection"), std::string::npos) << problems[0];
  }
  auto set = sinks(b.sink(secretFile(b.dir.path, "right", "pa55-word\n").string()));
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/2"));
  ASSERT_TRUE(set->waitIdle(milliseconds(10000)));
  EXPECT_EQ(set->counters()[0].sent, 1u);
  const auto got = sub.alarmsFor("site/alarms/r1", {"r1/t7/2"}, 5);
  ASSERT_EQ(got.size(), 1u) << "only the alarm of the sink that logged in";
  EXPECT_EQ(got[0].alarm_id(), "r1/t7/2");
}

TEST(SinkMqttTls, ABrokerTheCaDidNotSignGetsNothing) {
  SecureBroker b;
  if (!fs::exists(testing::kMosquitto)) GTEST_SKIP() << testing::kMosquitto << " missing (Debian package mosquitto)";
  ASSERT_TRUE(b.start()) << slurp(b.dir.path / "mosquitto.log");
  std::string text = b.sink(secretFile(b.dir.path, "right", "pa55-word\n").string());
  text.replace(text.find(b.p.ca.string()), b.p.ca.string().size(), b.p.other_ca.string());
  auto set = sinks(text);
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  EXPECT_FALSE(set->waitIdle(milliseconds(2000)));
  EXPECT_EQ(set->counters()[0].sent, 0u);
}

TEST(SinkCommand, TheHookGetsACleanEnvironmentAndNoneOfTheNodesFiles) {
  TempDir dir;
  setenv("PANOPTES_TEST_SECRET", "hunter2", 1);
  const int leaked = dup2(STDERR_FILENO, 57);  // as a socket the node forgot to mark close-on-exec
  ASSERT_EQ(leaked, 57);
  const fs::path env_out = dir.path / "env.txt", fds_out = dir.path / "fds.txt";
  auto set = sinks("sinks { command { argv: \"/bin/sh\" argv: \"-c\" argv: \"env > " + env_out.string() +
                   "; exec ls /proc/self/fd > " + fds_out.string() + "\" env: \"SITE=lobby\" env: \"LANG=de_DE.UTF-8\" } }");
  ASSERT_TRUE(set);
  set->publish(alarm("r1/t7/1"));
  ASSERT_TRUE(set->waitIdle(milliseconds(5000)));
  close(leaked);
  unsetenv("PANOPTES_TEST_SECRET");
  EXPECT_EQ(set->counters()[0].sent, 1u);
  const std::string env = slurp(env_out);
  EXPECT_EQ(env.find("PANOPTES_TEST_SECRET"), std::string::npos) << env;
  EXPECT_NE(env.find("SITE=lobby\n"), std::string::npos) << env;
  EXPECT_NE(env.find("LANG=de_DE.UTF-8\n"), std::string::npos) << "the sink's env wins: " << env;
  EXPECT_EQ(env.find("LANG=C.UTF-8"), std::string::npos) << env;
  EXPECT_NE(env.find("PATH=/usr/local/bin:/usr/bin:/bin\n"), std::string::npos) << env;
  std::vector<std::string> fds;
  std::istringstream lines(slurp(fds_out));
  for (std::string fd; std::getline(lines, fd);) fds.push_back(fd);
  // stdin, stdout, stderr and ls's handle on /proc/self/fd: nothing of the node's.
  EXPECT_EQ(fds, (std::vector<std::string>{"0", "1", "2", "3"}));
}

TEST(SinkCommand, AnEnvEntryMustBeNameEqualsValue) {
  for (const char* bad : {"NOEQUALS", "=x", "1ST=x", "A B=x"}) {
    const auto made = makeSinks(std::string("sinks { command { argv: \"true\" env: \"") + bad + "\" } }");
    ASSERT_EQ(made.errors.size(), 1u) << bad;
    EXPECT_EQ(made.errors[0], "sinks[0].command: env[0]: must be NAME=value (a name of letters, digits and _)") << bad;
  }
}

}  // namespace
}  // namespace panoptes::alarm
