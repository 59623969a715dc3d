// chute watch follows the job's server-sent events: it ends as soon as the job does, not at
// its next poll, and says that the end is unknown while the flow is not yet steady.
#include <gtest/gtest.h>

#include <chrono>

#include "e2e/daemon.hpp"
#include "server/test_util.hpp"

using chute::e2e::Daemon;
using nlohmann::json;

TEST(Watch, FollowsTheLiveEventsAndEndsWhenTheJobEndsNotAtTheNextPoll) {
  chute::test::TempDir dir;
  Daemon d(dir.path() / "data");
  d.start();
  auto c = d.client();
  const std::string id = chute::e2e::post_json(c, "/v1/jobs", chute::e2e::steady_spec(31), 201)["id"];
  const auto t0 = std::chrono::steady_clock::now();
  // polling every 60 s would see the end only after a minute; the job takes a few seconds
  const auto w = chute::e2e::run_program(CHUTE_BIN, {"watch", id, "--interval", "60", "--server", d.url()}, 120);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(w.exit_code, 0) << w.err;
  EXPECT_LT(wall, 45.0) << w.err;
  EXPECT_EQ(chute::e2e::get_json(c, "/v1/jobs/" + id)["status"], "completed");
  EXPECT_NE(w.err.find(id + ": completed"), std::string::npos) << w.err;
  // one line per phase (stderr is not a terminal); the transient's end is unknown, and said so
  EXPECT_NE(w.err.find("phase transient, t = "), std::string::npos) << w.err;
  EXPECT_NE(w.err.find("end unknown until steady (at most "), std::string::npos) << w.err;
  EXPECT_EQ(w.err.find(" of 0.0"), std::string::npos) << w.err;
}
