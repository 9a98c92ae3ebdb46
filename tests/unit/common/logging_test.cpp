// logging::init: protobuf's own log lines reach the project's log, rate
// limited, so a stream of payloads with invalid UTF-8 cannot flood it.
#include <memory>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include "panoptes/common/logging.hpp"
#include "panoptes/status.pb.h"

namespace panoptes {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(Logging, ProtobufLinesGoToTheLogAtMostOneASecond) {
  logging::init("logging-test");
  std::ostringstream out;
  spdlog::default_logger()->sinks().push_back(std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
  // A NodeStatus whose node_id (a proto3 string) is not UTF-8: protobuf
  // refuses it and logs why, once per parse.
  msg::NodeStatus bad;
  bad.set_node_id("node");
  std::string bytes = bad.SerializeAsString();
  bytes[bytes.size() - 1] = '\xff';
  for (int i = 0; i < 50; ++i) {
    msg::NodeStatus s;
    EXPECT_FALSE(s.ParseFromString(bytes));
  }
  spdlog::default_logger()->flush();
  const std::string text = out.str();
  EXPECT_EQ(count(text, "invalid UTF-8"), 1u) << text;
  EXPECT_NE(text.find("[logging-test]"), std::string::npos) << "not in the project's format: " << text;
  spdlog::default_logger()->sinks().pop_back();
}

}  // namespace
}  // namespace panoptes
