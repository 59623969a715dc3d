// chute watch follows the job's server-sent events: it ends as soon as the job does, not at
// its next poll, and says that the end is unknown while the flow is not yet steady.
#include <gtest/gtest.h>

#include <chrono>

#include "e2e/daemon.hpp"

using namespace chute::e2e;
using nlohmann::json;

TEST(Watch, FollowsTheLiveEventsAndEndsWhenTheJobEndsNotAtTheNextPoll) {
  TempDaemon d;
  auto c = d.client();
  // the one worker is busy, so the watched job is still queued when watch begins
  const std::string blocker = chute::e2e::post_json(c, "/v1/jobs", chute::e2e::endless_spec(30), 201)["id"];
  const std::string id = chute::e2e::post_json(c, "/v1/jobs", chute::e2e::steady_spec(31), 201)["id"];
  // polling every 60 s would see the end only after a minute; the job takes a few seconds
  chute::e2e::Program watcher(CHUTE_BIN, {"watch", id, "--interval", "60", "--server", d.url()});
  // the blocker runs until watch has shown the job queued, however long watch takes to start
  ASSERT_TRUE(wait_for([&] { return watcher.err().find(id + ": queued") != std::string::npos; }, 60))
      << watcher.err();
  const auto t0 = std::chrono::steady_clock::now();
  chute::e2e::post_json(c, "/v1/jobs/" + blocker + "/cancel", "", 202);
  const chute::e2e::Finished w = watcher.wait(120);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(w.exit_code, 0) << w.err;
  EXPECT_LT(wall, 45.0) << w.err;
  EXPECT_EQ(chute::e2e::get_json(c, "/v1/jobs/" + id)["status"], "completed");
  // one line per status and phase (stderr is not a terminal), in order
  const auto at = [&](const std::string& s) { return w.err.find(s); };
  ASSERT_NE(at(id + ": queued"), std::string::npos) << w.err;
  ASSERT_NE(at("phase transient, t = "), std::string::npos) << w.err;
  ASSERT_NE(at(id + ": completed"), std::string::npos) << w.err;
  EXPECT_LT(at(id + ": queued"), at("phase transient"));
  EXPECT_LT(at("phase transient"), at(id + ": completed"));
  // the transient's end is unknown, and said so with its bound: t_start + t_transient_max + t_sample
  EXPECT_NE(at("end unknown until steady (at most 5.0)"), std::string::npos) << w.err;
  EXPECT_EQ(at(" of 0.0"), std::string::npos) << w.err;
}
