// The console section of a site: checked with the rest, errors naming the
// file, the line and the field.
#include <gtest/gtest.h>

#include "panoptes/common/config.hpp"

namespace panoptes::config {
namespace {

std::string errorsOf(const std::string& console) {
  const std::string text = "name: \"s\"\nrequire_calibration: false\ncameras { id: \"cam1\" synthetic {} }\n" + console;
  const LoadResult r = parseSite(text, "site.pbtxt");
  return r.errors.str();
}

TEST(ConsoleConfig, DefaultsListenOnLoopbackOnly) {
  EXPECT_EQ(errorsOf(""), "");
  EXPECT_EQ(errorsOf("console { port: 0 }\n"), "");
  Site s;
  EXPECT_EQ(s.console().listen_address(), "127.0.0.1");
  EXPECT_EQ(s.console().port(), 8080u);
  EXPECT_TRUE(isLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(isLoopbackAddress("127.3.2.1"));
  EXPECT_TRUE(isLoopbackAddress("::1"));
  EXPECT_TRUE(isLoopbackAddress("localhost"));
  EXPECT_FALSE(isLoopbackAddress("0.0.0.0"));
  EXPECT_FALSE(isLoopbackAddress("::"));
  EXPECT_FALSE(isLoopbackAddress("10.1.2.3"));
  EXPECT_FALSE(isLoopbackAddress("example.org"));
}

TEST(ConsoleConfig, BeyondLoopbackOnlyWithAPasswordFile) {
  const std::string e = errorsOf("console {\n  listen_address: \"0.0.0.0\"\n}\n");
  EXPECT_NE(e.find("site.pbtxt:5:3: console.listen_address: '0.0.0.0' is not a loopback address: set console.password_file"),
            std::string::npos)
      << e;
  EXPECT_EQ(errorsOf("console { listen_address: \"0.0.0.0\" password_file: \"console.passwd\" }\n"), "");
}

TEST(ConsoleConfig, BadValuesAreNamed) {
  const std::string e = errorsOf(
      "console {\n"
      "  listen_address: \"not an address\"\n"
      "  port: 70000\n"
      "  session_lifetime_s: 0\n"
      "  tls_certificate_file: \"cert.pem\"\n"
      "  jpeg_max_fps: 0\n"
      "  jpeg_quality: 101\n"
      "  camera_timeout_s: -1\n"
      "  max_viewers: 0\n"
      "  expected_nodes: \"\"\n"
      "}\n");
  for (const char* want : {"site.pbtxt:5:3: console.listen_address: must be an IPv4 or IPv6 address",
                           "site.pbtxt:6:3: console.port: must be within 0..65535",
                           "site.pbtxt:7:3: console.session_lifetime_s: must be greater than 0",
                           "site.pbtxt:8:3: console.tls_certificate_file: give both tls_certificate_file and tls_key_file",
                           "site.pbtxt:9:3: console.jpeg_max_fps: must be within (0, 30]",
                           "site.pbtxt:10:3: console.jpeg_quality: must be within 1..100",
                           "site.pbtxt:11:3: console.camera_timeout_s: must be greater than 0",
                           "site.pbtxt:12:3: console.max_viewers: must be at least 1",
                           "site.pbtxt:13:3: console.expected_nodes[0]: node id is empty"})
    EXPECT_NE(e.find(want), std::string::npos) << want << "\nin:\n" << e;
  EXPECT_NE(errorsOf("console { bogus: 1 }\n").find("site.pbtxt:4"), std::string::npos);
}

}  // namespace
}  // namespace panoptes::config
