// Access to the console: the password file, sessions that expire, the
// brake on guessing, the helpers that read headers.
#include <gtest/gtest.h>

#include "panoptes/console/auth.hpp"

namespace panoptes::console {
namespace {

constexpr Nanos kS = kNsPerSecond;
// openssl passwd -6 -salt panoptessalt 'correct horse'
constexpr const char* kHash =
    "$6$panoptessalt$h4pmjcSo.FZYg5zEJXuqgU6SxxF4wIfiOkClXQhOiLPEgJhNxh489krvxpX1lrQjtshY.jquNPCdg/zPf1lnq0";

TEST(ConsoleUsers, VerifyTheirPasswordsAgainstCryptHashes) {
  const auto users = Users::parse(std::string("# operators\n\nann:") + kHash + "\n  bob : " + kHash + "  # same\n", "pw");
  ASSERT_TRUE(users) << users.error().str();
  EXPECT_EQ(users->size(), 2u);
  EXPECT_TRUE(users->verify("ann", "correct horse"));
  EXPECT_TRUE(users->verify("bob", "correct horse"));
  EXPECT_FALSE(users->verify("ann", "correct horse "));
  EXPECT_FALSE(users->verify("ann", ""));
  EXPECT_FALSE(users->verify("carl", "correct horse"));  // unknown user, same time spent
}

TEST(ConsoleUsers, BadFilesAreRefusedNamingTheLine) {
  auto bad = [](const std::string& text) {
    const auto u = Users::parse(text, "console.passwd");
    EXPECT_FALSE(u) << text;
    return u ? std::string() : u.error().str();
  };
  EXPECT_EQ(bad("\n\nann\n"), "console.passwd:3: expected 'name:HASH' (HASH from 'openssl passwd -6')");
  EXPECT_NE(bad("ann:abJnggxhB/yJU\n").find("console.passwd:1: user 'ann': not a crypt(3) hash"), std::string::npos);
  EXPECT_NE(bad("ann:$1$ab$e2KlfqG5YBMTjSz7XF.Eu1\n").find("MD5"), std::string::npos);
  EXPECT_NE(bad("ann:$6$\n").find("libcrypt does not know"), std::string::npos);
  EXPECT_NE(bad(std::string("ann:") + kHash + "\nann:" + kHash + "\n").find("console.passwd:2: user 'ann' is listed twice"),
            std::string::npos);
  EXPECT_NE(bad(std::string("a b:") + kHash).find("user name"), std::string::npos);
  EXPECT_EQ(bad("# nobody\n"), "console.passwd: no user (lines 'name:HASH')");
}

TEST(ConsoleSessions, ExpireAfterTheirLifetime) {
  Sessions s(10 * kS, 2);
  s.create("t1", "ann", "c1", 100 * kS);
  const auto got = s.check("t1", 105 * kS);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->user, "ann");
  EXPECT_EQ(got->csrf, "c1");
  EXPECT_FALSE(s.check("t2", 105 * kS));
  EXPECT_FALSE(s.check("t1", 110 * kS));  // expired
  EXPECT_EQ(s.size(), 0u);
  // Full: the one that expires first goes.
  s.create("a", "ann", "x", 200 * kS);
  s.create("b", "bob", "y", 201 * kS);
  s.create("c", "cat", "z", 202 * kS);
  EXPECT_FALSE(s.check("a", 203 * kS));
  EXPECT_TRUE(s.check("b", 203 * kS));
  EXPECT_TRUE(s.check("c", 203 * kS));
  s.remove("b");
  EXPECT_FALSE(s.check("b", 203 * kS));
}

TEST(ConsoleLogin, FailuresAreThrottled) {
  LoginThrottle t(3, 60 * kS);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(t.allowed(i * kS));
    t.failed(i * kS);
  }
  EXPECT_FALSE(t.allowed(3 * kS));
  EXPECT_EQ(t.retryAfter(3 * kS), 57 * kS);
  EXPECT_TRUE(t.allowed(61 * kS));  // the first failure left the window
  EXPECT_EQ(t.retryAfter(61 * kS), 0);
}

TEST(ConsoleAccess, HeadersAndTokensAreRead) {
  EXPECT_EQ(cookieValue("a=1; panoptes_session=abc ; b=2", "panoptes_session").value_or("-"), "abc");
  EXPECT_FALSE(cookieValue("a=1; b", "panoptes_session"));
  EXPECT_FALSE(cookieValue("", "panoptes_session"));
  EXPECT_EQ(bearerToken("Bearer s3cret").value_or("-"), "s3cret");
  EXPECT_EQ(bearerToken("bearer  s3cret ").value_or("-"), "s3cret");
  EXPECT_FALSE(bearerToken("Basic dXNlcjpwdw=="));
  EXPECT_FALSE(bearerToken("Bearer "));
  EXPECT_TRUE(constantTimeEquals("abc", "abc"));
  EXPECT_FALSE(constantTimeEquals("abc", "abd"));
  EXPECT_FALSE(constantTimeEquals("abc", "abcd"));
  EXPECT_FALSE(constantTimeEquals("", "a"));
  const std::uint8_t bytes[] = {0x00, 0x7f, 0xff};
  EXPECT_EQ(toHex(bytes), "007fff");
  const auto token = parseToken("0123456789abcdef\n", "tok");
  ASSERT_TRUE(token);
  EXPECT_EQ(*token, "0123456789abcdef");
  EXPECT_FALSE(parseToken("short\n", "tok"));
  EXPECT_FALSE(parseToken("0123456789abcdef\nmore\n", "tok"));
  EXPECT_FALSE(parseToken("0123456789 abcdef\n", "tok"));
}

}  // namespace
}  // namespace panoptes::console
