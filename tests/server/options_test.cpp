// chuted's command line: defaults, addresses, the token rule for non-loopback hosts.
#include <gtest/gtest.h>

#include <fstream>

#include "server/options.hpp"
#include "server/test_util.hpp"

using namespace chute::server;

TEST(DaemonOptions, DefaultsToLoopbackPort8080AndOneWorker) {
  const DaemonOptions o = parse_daemon_options({"--data", "/tmp/x"});
  EXPECT_EQ(o.host, "127.0.0.1");
  EXPECT_EQ(o.port, 8080);
  EXPECT_EQ(o.service.workers, 1);
  EXPECT_EQ(o.service.data_dir, "/tmp/x");
  EXPECT_EQ(o.durability, Durability::full);
  EXPECT_EQ(o.front.threads, 16);
  EXPECT_EQ(o.front.max_connections, 512);
  EXPECT_DOUBLE_EQ(o.front.header_timeout_s, 5);
  EXPECT_DOUBLE_EQ(o.front.keep_alive_idle_s, 5);
  EXPECT_DOUBLE_EQ(o.front.body_timeout_s, 30);
}

TEST(DaemonOptions, ParsesTheHttpClientLimitsAndRefusesBadOnes) {
  const DaemonOptions o = parse_daemon_options({"--max-connections", "64", "--header-timeout", "1.5",
                                                "--keep-alive-idle", "0.5", "--body-timeout", "12"});
  EXPECT_EQ(o.front.max_connections, 64);
  EXPECT_DOUBLE_EQ(o.front.header_timeout_s, 1.5);
  EXPECT_DOUBLE_EQ(o.front.keep_alive_idle_s, 0.5);
  EXPECT_DOUBLE_EQ(o.front.body_timeout_s, 12);
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--max-connections", "0"}, {"--header-timeout", "0"}, {"--keep-alive-idle", "-1"},
           {"--body-timeout", "forever"}, {"--http-threads", "0"}}) {
    EXPECT_THROW(parse_daemon_options(args), UsageError) << args[0];
  }
}

TEST(DaemonOptions, TheUsageDescribesEveryFlag) {
  for (const char* flag : {"--data", "--listen", "--workers", "--cores", "--token-file", "--progress-every",
                           "--durability", "--max-grains", "--max-time", "--max-steps", "--max-queued", "--max-body",
                           "--http-threads", "--max-connections", "--header-timeout", "--keep-alive-idle",
                           "--body-timeout"}) {
    // each flag has a line of its own that starts with it
    EXPECT_NE(std::string(kDaemonUsage).find(std::string("\n  ") + flag + " "), std::string::npos) << flag;
  }
}

TEST(DaemonOptions, ParsesEveryFlag) {
  const DaemonOptions o =
      parse_daemon_options({"--listen", "127.0.0.2:0", "--workers", "3", "--max-body", "4096", "--max-grains", "500",
                            "--max-time", "50", "--max-steps", "9000", "--max-queued", "7", "--progress-every", "0.5",
                            "--durability", "normal", "--http-threads", "4", "--cores", "2"});
  EXPECT_EQ(o.host, "127.0.0.2");
  EXPECT_EQ(o.port, 0);
  EXPECT_EQ(o.service.workers, 3);
  EXPECT_EQ(o.front.max_body, 4096u);
  EXPECT_EQ(o.service.limits.max_grains, 500);
  EXPECT_DOUBLE_EQ(o.service.limits.max_sim_time, 50);
  EXPECT_EQ(o.service.limits.max_steps, 9000u);
  EXPECT_EQ(o.service.limits.max_queued, 7u);
  EXPECT_DOUBLE_EQ(o.service.progress_event_s, 0.5);
  EXPECT_EQ(o.durability, Durability::normal);
  EXPECT_EQ(o.front.threads, 4);
  EXPECT_EQ(o.service.cores, 2);
}

TEST(DaemonOptions, RefusesANonLoopbackAddressWithoutAToken) {
  EXPECT_THROW(parse_daemon_options({"--listen", "0.0.0.0:8080"}), UsageError);
  EXPECT_THROW(parse_daemon_options({"--listen", "192.168.1.4:8080"}), UsageError);
  const DaemonOptions o = parse_daemon_options({"--listen", "0.0.0.0:8080", "--token-file", "/etc/chute/token"});
  EXPECT_EQ(o.host, "0.0.0.0");
  EXPECT_EQ(o.token_file, "/etc/chute/token");
}

TEST(DaemonOptions, RefusesMalformedValues) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--workers", "-1"}, {"--workers", "two"}, {"--listen", "8080"}, {"--listen", "127.0.0.1:70000"},
           {"--durability", "maybe"}, {"--max-body", "10"}, {"--bogus"}, {"--data"}}) {
    EXPECT_THROW(parse_daemon_options(args), UsageError) << args[0];
  }
}

TEST(DaemonOptions, KnowsWhichHostsAreLoopback) {
  EXPECT_TRUE(is_loopback("127.0.0.1"));
  EXPECT_TRUE(is_loopback("127.255.0.9"));
  EXPECT_TRUE(is_loopback("localhost"));
  EXPECT_TRUE(is_loopback("::1"));
  EXPECT_FALSE(is_loopback("0.0.0.0"));
  EXPECT_FALSE(is_loopback("10.0.0.1"));
  EXPECT_FALSE(is_loopback("example.org"));
}

TEST(DaemonOptions, ReadsTheTokenFromTheFirstLineAndRefusesShortOnes) {
  chute::test::TempDir dir;
  std::ofstream(dir.path() / "good") << "  s3cret-token-0123456789  \nsecond line\n";
  EXPECT_EQ(read_token(dir.path() / "good"), "s3cret-token-0123456789");
  std::ofstream(dir.path() / "short") << "abc\n";
  EXPECT_THROW(read_token(dir.path() / "short"), UsageError);
  EXPECT_THROW(read_token(dir.path() / "missing"), UsageError);
}
