#include <sstream>

#include <gtest/gtest.h>

#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes {
namespace {

Flags::Outcome run(Flags& f, std::vector<const char*> args, std::string* err = nullptr) {
  args.insert(args.begin(), "prog");
  std::ostringstream o, e;
  auto r = f.parse(static_cast<int>(args.size()), args.data(), o, e);
  if (err) *err = e.str() + o.str();
  return r;
}

TEST(Flags, ParsesValuesFlagsAndPositionals) {
  Flags f("prog", "test");
  f.option("config", "FILE", "site").option("count", "N", "n", "5").flag("verbose", "v");
  ASSERT_EQ(run(f, {"--config", "a.pbtxt", "--verbose", "pos", "--count=7"}), Flags::Outcome::Ok);
  EXPECT_EQ(f.get("config"), "a.pbtxt");
  EXPECT_TRUE(f.isSet("verbose"));
  std::ostringstream e;
  EXPECT_EQ(f.getInt("count", e), 7);
  ASSERT_EQ(f.positional().size(), 1u);
}

TEST(Flags, DefaultsAndErrors) {
  Flags f("prog", "test");
  f.option("count", "N", "n", "5").flag("verbose", "v");
  std::string err;
  ASSERT_EQ(run(f, {}), Flags::Outcome::Ok);
  std::ostringstream e;
  EXPECT_EQ(f.getInt("count", e), 5);
  EXPECT_EQ(run(f, {"--nope"}, &err), Flags::Outcome::Error);
  EXPECT_NE(err.find("unknown option --nope"), std::string::npos);
  EXPECT_EQ(run(f, {"--count"}, &err), Flags::Outcome::Error);
  EXPECT_NE(err.find("needs a value"), std::string::npos);
  ASSERT_EQ(run(f, {"--count", "x"}), Flags::Outcome::Ok);
  EXPECT_FALSE(f.getInt("count", e).has_value());
  EXPECT_EQ(run(f, {"--help"}, &err), Flags::Outcome::Help);
  EXPECT_NE(err.find("--count N"), std::string::npos);
}

TEST(Time, PercentilesAndRate) {
  Percentiles p;
  for (int i = 1; i <= 100; ++i) p.add(i);
  EXPECT_NEAR(p.percentile(50), 50.5, 1e-9);
  EXPECT_NEAR(p.percentile(99), 99.01, 1e-9);
  EXPECT_EQ(Percentiles().percentile(50), 0.0);
  RateMeter r(1.0);
  for (int i = 0; i < 30; ++i) r.tick(i * kNsPerSecond / 30);
  EXPECT_NEAR(r.rate(kNsPerSecond - 1), 30.0, 1.0);
  EXPECT_EQ(formatIso(0), "1970-01-01T00:00:00.000Z");
}

TEST(Time, StageProfile) {
  StageProfile p({"a", "b"}, 4);
  for (int i = 1; i <= 8; ++i) p.add(0, i * 1000);  // 1..8 us; the last 4 kept for percentiles
  p.add(7, 1);                                      // no such stage: ignored
  auto f = p.figures();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].name, "a");
  EXPECT_EQ(f[0].count, 8u);
  EXPECT_NEAR(f[0].mean_us, 4.5, 1e-9);  // over every lap
  EXPECT_NEAR(f[0].p50_us, 6.5, 1e-9);   // over the last 4: 5..8
  EXPECT_EQ(f[1].count, 0u);
  EXPECT_EQ(f[1].mean_us, 0.0);
  p.reset();
  EXPECT_EQ(p.figures()[0].count, 0u);
}

}  // namespace
}  // namespace panoptes
