#pragma once
// Shared by the sink tests (sinks_test, sink_security_test): a sample
// alarm, scratch folders, and a SinkSet built from site text.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "panoptes/alarm/sinks.hpp"
#include "panoptes/config/site.pb.h"
#include "support/temp_dir.hpp"

namespace panoptes::alarm::sink_test {

inline msg::Alarm alarm(const std::string& id, const std::string& rule = "r1") {
  msg::Alarm a;
  a.set_alarm_id(id);
  a.set_rule_id(rule);
  a.set_rule_kind("zone_intrusion");
  a.set_state(msg::RAISED);
  a.set_severity(msg::WARNING);
  a.add_target_ids(7);
  a.set_raised_time_ns(1'765'000'000'000'000'000);
  a.set_time_ns(1'765'000'000'000'000'000);
  a.set_message("target 7 in zone 'lobby'");
  a.mutable_evidence()->add_cameras("cam1");
  return a;
}

struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("panoptes_sink_test") {}
};

// A data folder for the outboxes of sinks made without one, kept until the
// test program ends.
inline std::filesystem::path scratchDataDir() {
  static std::vector<std::unique_ptr<TempDir>> dirs;
  dirs.push_back(std::make_unique<TempDir>());
  return dirs.back()->path;
}

// What SinkSet::create made of `text` (a site's sinks), errors and all.
inline SinkSetOrErrors makeSinks(const std::string& text, SinkEnvironment env = {}) {
  config::Site site;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &site)) << text;
  if (env.data_dir.empty()) env.data_dir = scratchDataDir();
  return SinkSet::create(site.sinks(), env);
}

// The sinks of `text`; each config error is a test failure.
inline std::unique_ptr<SinkSet> sinks(const std::string& text, SinkEnvironment env = {}) {
  auto made = makeSinks(text, std::move(env));
  for (const auto& e : made.errors) ADD_FAILURE() << e;
  return std::move(made.sinks);
}

}  // namespace panoptes::alarm::sink_test
