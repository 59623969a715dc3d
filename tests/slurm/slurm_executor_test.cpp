// The slurm executor against a real one-machine Slurm (tests/slurm/start-cluster.sh): jobs
// submitted through chuted run as batch jobs (seen in squeue) and end with the result of the
// local executor, bit for bit but for wall-clock fields, through a requeue, a time limit
// signalled before it strikes, a SIGKILL of chuted, and as campaign members; a cancel
// checkpoints and scancels; a job Slurm refuses fails with Slurm's reason.
// Skipped, loudly, only where the Slurm daemons cannot start here; with CHUTE_REQUIRE_SLURM=1
// (CI) that is a failure instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <thread>

#include <unistd.h>

#include "e2e/daemon.hpp"
#include "server/options.hpp"
#include "server/slurm_executor.hpp"

using namespace chute::e2e;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// `name` found on PATH (run_program wants a path).
std::string tool(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string d; std::getline(dirs, d, ':');) {
    if (!d.empty() && ::access((fs::path(d) / name).c_str(), X_OK) == 0) return (fs::path(d) / name).string();
  }
  return "/usr/bin/" + name;
}

// The cluster, started once per test process (the script leaves a running one alone).
struct Cluster {
  bool up = false;
  std::string why;
};
const Cluster& cluster() {
  static const Cluster c = [] {
    Cluster c;
    const chute::e2e::Finished f = run_program(tool("bash"), {START_CLUSTER, SLURM_CLUSTER_DIR}, 120);
    c.up = f.exit_code == 0;
    c.why = f.out + f.err;
    if (c.up) ::setenv("SLURM_CONF", (fs::path(SLURM_CLUSTER_DIR) / "slurm.conf").c_str(), 1);
    return c;
  }();
  return c;
}

class SlurmExecutor : public ::testing::Test {
 protected:
  void SetUp() override {
    const Cluster& c = cluster();
    if (!c.up) {
      const char* required = std::getenv("CHUTE_REQUIRE_SLURM");
      if (required && std::string(required) == "1") FAIL() << "CHUTE_REQUIRE_SLURM=1 but Slurm did not start:\n" << c.why;
      GTEST_SKIP() << "SKIPPED: the Slurm daemons cannot start on this machine:\n" << c.why;
    }
    root_ = fs::temp_directory_path() / ("chute-slurm-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override {
    // batch jobs of this test's daemon do not outlive it
    for (const std::string& sid : submitted_) run_program(tool("scancel"), {sid}, 30);
    if (!HasFailure() && !root_.empty()) fs::remove_all(root_);
  }

  std::vector<std::string> slurm_args(std::vector<std::string> more = {}) const {
    std::vector<std::string> a = {"--executor", "slurm", "--slurm-partition", "debug", "--slurm-poll", "0.2",
                                  "--slurm-chute", CHUTE_BIN};
    a.insert(a.end(), more.begin(), more.end());
    return a;
  }

  // The job's events of `type`.
  std::vector<json> events(httplib::Client& c, const std::string& id, const std::string& type) {
    std::vector<json> out;
    const json page = get_json(c, "/v1/jobs/" + id + "/events?limit=10000");
    for (const json& e : page["events"]) {
      if (e["type"] == type) out.push_back(e);
    }
    return out;
  }
  // The Slurm job ids the daemon recorded for job `id` (and remembered for TearDown).
  std::vector<std::string> slurm_jobs(httplib::Client& c, const std::string& id) {
    std::vector<std::string> ids;
    for (const json& e : events(c, id, "slurm_submitted")) ids.push_back(e["data"]["slurm_job"]);
    for (const std::string& s : ids) {
      if (std::find(submitted_.begin(), submitted_.end(), s) == submitted_.end()) submitted_.push_back(s);
    }
    return ids;
  }
  std::string slurm_state(const std::string& sid) {
    std::string s = run_program(tool("squeue"), {"-h", "--states=all", "-j", sid, "-o", "%T"}, 30).out;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }

  fs::path root_;
  std::vector<std::string> submitted_;
};

// The result document without the wall-clock fields (and the parts that differ by design: none).
json result_without_timing(const std::string& text) {
  json j = json::parse(text);
  j["performance"].erase("wall_s");
  j["performance"].erase("particle_steps_per_s");
  return j;
}

std::string submit(httplib::Client& c, const std::string& spec) { return post_json(c, "/v1/jobs", spec, 201)["id"]; }

std::string profiles(httplib::Client& c, const std::string& id) {
  auto r = c.Get("/v1/jobs/" + id + "/profiles");
  EXPECT_TRUE(r && r->status == 200) << (r ? r->body : "no answer");
  return r ? r->body : "{}";
}

// The result of `spec` from the local executor (one worker), as GET /profiles gives it.
json local_result(const fs::path& data, const std::string& spec, const std::string& ends = "completed") {
  Daemon d(data);
  auto c = d.client();
  const std::string id = submit(c, spec);
  const json job = wait_final(c, id, 120);
  EXPECT_EQ(job["status"], ends) << job.dump() << d.log();
  return result_without_timing(profiles(c, id));
}

// About 40000 steps (a few seconds on one loaded core), checkpointed every 0.3 time units.
std::string longer_spec(int seed) {
  json j = json::parse(chute::e2e::checkpointed_spec(seed, 40000, 0.3));
  j["checkpoint"]["keep"] = 3;
  return j.dump();
}

}  // namespace

TEST_F(SlurmExecutor, JobRunsUnderSlurmAndEndsAsTheLocalRun) {
  const std::string spec = chute::e2e::steady_spec(11);
  const json local = local_result(root_ / "local", spec);

  Daemon d(root_ / "slurm", slurm_args());
  auto c = d.client();
  const std::string id = submit(c, spec);
  std::vector<std::string> sids;
  ASSERT_TRUE(wait_for([&] { return !(sids = slurm_jobs(c, id)).empty(); }, 30)) << d.log();
  // the scheduler has it (pending, running, or already completed while slurmctld remembers it)
  const std::string state = slurm_state(sids[0]);
  EXPECT_TRUE(state == "PENDING" || state == "RUNNING" || state == "COMPLETING" || state == "COMPLETED") << state;
  const json job = wait_final(c, id, 120);
  ASSERT_EQ(job["status"], "completed") << job.dump() << d.log();
  EXPECT_EQ(slurm_state(sids[0]), "COMPLETED");
  EXPECT_EQ(sids.size(), 1u);
  EXPECT_EQ(result_without_timing(profiles(c, id)), local);
  // the events the local executor gives: started, phases, steady, result, completed
  EXPECT_EQ(events(c, id, "started").size(), 1u);
  EXPECT_EQ(events(c, id, "steady_reached").size(), 1u);
  EXPECT_EQ(events(c, id, "result_published").size(), 1u);
  EXPECT_FALSE(events(c, id, "phase_changed").empty());
  EXPECT_EQ(events(c, id, "started")[0]["data"]["threads"], 1);
}

TEST_F(SlurmExecutor, RequeueMidRunResumesFromCheckpointAndEndsIdentical) {
  const std::string spec = longer_spec(12);
  const json local = local_result(root_ / "local", spec, "capped");

  Daemon d(root_ / "slurm", slurm_args());
  auto c = d.client();
  const std::string id = submit(c, spec);
  ASSERT_TRUE(wait_for([&] { return !events(c, id, "checkpoint_written").empty(); }, 60)) << d.log();
  const std::string sid = slurm_jobs(c, id).at(0);
  ASSERT_EQ(slurm_state(sid), "RUNNING") << "the run ended before the requeue; make longer_spec longer";
  ASSERT_EQ(run_program(tool("scontrol"), {"requeue", sid}, 30).exit_code, 0);
  // a requeued job waits out a begin time (about two minutes): let it go now, but not within
  // the second of the requeue (slurmd refuses a launch with a credential as old as its revocation)
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(wait_for([&] {
    run_program(tool("scontrol"), {"update", "JobId=" + sid, "StartTime=now"}, 30);
    return slurm_state(sid) == "RUNNING";
  }, 60));
  const json job = wait_final(c, id, 180);
  ASSERT_EQ(job["status"], "capped") << job.dump() << d.log();
  EXPECT_EQ(slurm_jobs(c, id).size(), 1u) << "a requeue keeps the Slurm job";
  const std::vector<json> suspended = events(c, id, "suspended");
  ASSERT_FALSE(suspended.empty());
  EXPECT_NE(suspended[0]["data"]["reason"].get<std::string>().find("requeued"), std::string::npos) << suspended[0];
  const std::vector<json> resumed = events(c, id, "resumed");
  ASSERT_FALSE(resumed.empty()) << d.log();
  EXPECT_TRUE(resumed.back()["data"]["checkpoint"].is_string()) << resumed.back();
  EXPECT_EQ(result_without_timing(profiles(c, id)), local);
}

TEST_F(SlurmExecutor, TimeLimitSignalCheckpointsThenResumesIdentical) {
  // a minute's limit, signalled 52 s before it: each batch job gets SIGTERM some 8 s in,
  // checkpoints, and the run continues in a new batch job. The run is sized to take about
  // 30 s on this machine (from a timed local run of 20000 steps). When the machine got much
  // faster after that timing (a test beside it ended) and the run ended within its first
  // batch job, nothing was tested: the whole scenario runs again at four times the steps, a
  // run no batch job can finish in 8 s, and then must span several.
  auto sized = [](int steps) {
    json j = json::parse(chute::e2e::checkpointed_spec(13, steps, 2));
    j["protocol"]["t_sample"] = 40000;  // max_steps ends it
    return j.dump();
  };
  Daemon local(root_ / "local");
  auto lc = local.client();
  const auto t0 = std::chrono::steady_clock::now();
  wait_final(lc, submit(lc, sized(20000)), 120);
  const double s_per_20000 = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int steps = static_cast<int>(std::clamp(20000 * 30 / s_per_20000, 100000.0, 4000000.0));
  for (int attempt = 0; attempt < 2; ++attempt, steps *= 4) {
    const std::string spec = sized(steps);
    const std::string local_id = submit(lc, spec);  // the reference, meanwhile

    Daemon d(root_ / ("slurm-" + std::to_string(attempt)), slurm_args({"--slurm-time", "1", "--slurm-signal", "52"}));
    auto c = d.client();
    const std::string id = submit(c, spec);
    ASSERT_EQ(id, local_id);
    // while its first batch job runs, the job serves provisional profiles, as a local job does
    // (later, the partial result a signalled batch job leaves would be published anyway)
    json live;
    ASSERT_TRUE(wait_for([&] {
      if (!events(c, id, "suspended").empty()) return true;  // too late to tell
      const std::string status = get_json(c, "/v1/jobs/" + id)["status"];
      if (status != "queued" && status != "running") return true;  // ended: told below
      const auto r = c.Get("/v1/jobs/" + id + "/profiles");
      if (!r || r->status != 200 || r->get_header_value("X-Chute-Provisional") != "true") return false;
      live = json::parse(r->body);
      return true;
    }, 60)) << d.log();
    const json job = wait_final(c, id, 240 * (attempt + 1));
    ASSERT_EQ(job["status"], "capped") << job.dump() << d.log();
    const std::vector<std::string> sids = slurm_jobs(c, id);
    if (sids.size() < 2 && attempt == 0) {
      std::fprintf(stderr, "the run (%d steps) ended within its first batch job: again at %d steps\n", steps, 4 * steps);
      continue;
    }
    ASSERT_GE(sids.size(), 2u) << "the run (" << steps << " steps) ended within the first batch job\n" << d.log();
    ASSERT_FALSE(live.is_null()) << "no provisional profiles while the first batch job ran\n" << d.log();
    EXPECT_EQ(live["job"], id);
    EXPECT_EQ(live["provisional"], true);
    EXPECT_TRUE(live.contains("profiles")) << live.dump().substr(0, 400);
    const std::vector<json> suspended = events(c, id, "suspended");
    ASSERT_EQ(suspended.size(), sids.size() - 1);
    EXPECT_NE(suspended[0]["data"]["reason"].get<std::string>().find("Slurm job " + sids[0]), std::string::npos)
        << suspended[0];
    const std::vector<json> resumed = events(c, id, "resumed");
    ASSERT_EQ(resumed.size(), sids.size() - 1);
    for (const json& r : resumed) EXPECT_TRUE(r["data"]["checkpoint"].is_string()) << r;
    const json local_job = wait_final(lc, id, 240 * (attempt + 1));
    ASSERT_EQ(local_job["status"], "capped") << local_job.dump() << local.log();
    EXPECT_EQ(result_without_timing(profiles(c, id)), result_without_timing(profiles(lc, id)));
    return;
  }
}

TEST_F(SlurmExecutor, ChutedKilledWhileBatchJobsRunLosesNone) {
  const std::string a = longer_spec(14), b = longer_spec(15);
  const json local_a = local_result(root_ / "local-a", a, "capped");
  const json local_b = local_result(root_ / "local-b", b, "capped");

  Daemon d(root_ / "slurm", slurm_args());
  std::string ia, ib;
  {
    auto c = d.client();
    ia = submit(c, a);
    ib = submit(c, b);
    ASSERT_TRUE(wait_for([&] { return get_json(c, "/v1/jobs/" + ia)["status"] == "running"; }, 60)) << d.log();
    slurm_jobs(c, ia);
    slurm_jobs(c, ib);
  }
  d.kill9();
  std::this_thread::sleep_for(std::chrono::seconds(1));  // the batch jobs go on without chuted
  d.start();
  auto c = d.client();
  for (const auto& [id, local] : {std::pair{ia, local_a}, std::pair{ib, local_b}}) {
    const json job = wait_final(c, id, 180);
    ASSERT_EQ(job["status"], "capped") << job.dump() << d.log();
    EXPECT_EQ(slurm_jobs(c, id).size(), 1u) << "found again, not submitted twice";
    EXPECT_EQ(events(c, id, "result_published").size(), 1u);
    EXPECT_EQ(result_without_timing(profiles(c, id)), local) << id;
  }
}

TEST_F(SlurmExecutor, CancelCheckpointsThenScancels) {
  Daemon d(root_ / "slurm", slurm_args({"--slurm-cancel-grace", "20"}));
  auto c = d.client();
  const std::string id = submit(c, chute::e2e::endless_spec(16));
  ASSERT_TRUE(wait_for([&] { return get_json(c, "/v1/jobs/" + id)["status"] == "running"; }, 60)) << d.log();
  const std::string sid = slurm_jobs(c, id).at(0);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  post_json(c, "/v1/jobs/" + id + "/cancel", "", 202);
  const json job = wait_final(c, id, 60);
  ASSERT_EQ(job["status"], "cancelled") << job.dump() << d.log();
  const std::string state = slurm_state(sid);
  EXPECT_TRUE(state != "RUNNING" && state != "PENDING") << state;
  // the final checkpoint and the partial result, as a local cancel leaves them
  EXPECT_FALSE(events(c, id, "checkpoint_written").empty());
  const std::vector<json> results = events(c, id, "result_published");
  ASSERT_EQ(results.size(), 1u) << d.log();
  EXPECT_TRUE(results[0]["data"]["provisional"].get<bool>());
}

TEST_F(SlurmExecutor, ScancelOutsideChutedEndsTheJobCancelledNotResubmitted) {
  Daemon d(root_ / "slurm", slurm_args());
  auto c = d.client();
  const std::string id = submit(c, chute::e2e::endless_spec(18));
  ASSERT_TRUE(wait_for([&] { return get_json(c, "/v1/jobs/" + id)["status"] == "running"; }, 60)) << d.log();
  const std::string sid = slurm_jobs(c, id).at(0);
  ASSERT_EQ(run_program(tool("scancel"), {sid}, 30).exit_code, 0);
  const json job = wait_final(c, id, 60);
  ASSERT_EQ(job["status"], "cancelled") << job.dump() << d.log();
  EXPECT_EQ(slurm_jobs(c, id).size(), 1u);
  EXPECT_EQ(events(c, id, "cancel_requested").size(), 1u);
}

TEST_F(SlurmExecutor, JobSlurmRefusesFailsWithSlurmsReason) {
  Daemon d(root_ / "slurm", {"--executor", "slurm", "--slurm-partition", "no_such_partition", "--slurm-poll", "0.2",
                             "--slurm-chute", CHUTE_BIN});
  auto c = d.client();
  const std::string id = submit(c, chute::e2e::tiny_spec(17));
  const json job = wait_final(c, id, 60);
  ASSERT_EQ(job["status"], "failed") << job.dump();
  const std::string reason = job.dump();
  EXPECT_NE(reason.find("sbatch"), std::string::npos) << reason;
  EXPECT_NE(reason.find("partition"), std::string::npos) << reason;
}

TEST_F(SlurmExecutor, CampaignThroughSlurmEndsAsTheLocalOne) {
  const json doc = {{"name", "slurm-seeds"},
                    {"base", json::parse(chute::e2e::steady_spec(1))},
                    {"axes", {{"seed", {21, 22, 23}}}}};
  auto run_campaign = [&](Daemon& d) {
    auto c = d.client();
    const std::string cid = post_json(c, "/v1/campaigns", doc.dump(), 201)["id"];
    json v;
    wait_for([&] {
      v = get_json(c, "/v1/campaigns/" + cid);
      return v["state"] == "completed";
    }, 240);
    EXPECT_EQ(v["state"], "completed") << v.dump() << d.log();
    std::map<std::string, json> results;
    const json table = get_json(c, "/v1/campaigns/" + cid + "/table");
    for (const json& row : table["rows"]) {
      results[row["job"]] = result_without_timing(profiles(c, row["job"]));
    }
    return std::pair{results, get_json(c, "/v1/campaigns/" + cid + "/fits")};
  };
  Daemon local(root_ / "local");
  const auto [local_results, local_fits] = run_campaign(local);
  Daemon slurm(root_ / "slurm", slurm_args());
  const auto [slurm_results, slurm_fits] = run_campaign(slurm);
  auto c = slurm.client();
  ASSERT_EQ(slurm_results.size(), 3u);
  for (const auto& [id, r] : slurm_results) EXPECT_EQ(slurm_jobs(c, id).size(), 1u) << id;
  EXPECT_EQ(slurm_results, local_results);
  EXPECT_EQ(slurm_fits, local_fits);
}

// ---- without a cluster: the command line and what the executor reads from Slurm ----------

TEST(SlurmOptions, SlurmExecutorNeedsAPartitionAndTheFlagsNeedTheExecutor) {
  using chute::server::parse_daemon_options;
  using chute::server::UsageError;
  auto refused = [](const std::vector<std::string>& args) {
    try {
      parse_daemon_options(args);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused({"--executor", "slurm"}).find("--slurm-partition"), std::string::npos);
  EXPECT_NE(refused({"--slurm-partition", "debug"}).find("needs --executor slurm"), std::string::npos);
  EXPECT_NE(refused({"--executor", "pbs"}).find("--executor"), std::string::npos);
  EXPECT_NE(refused({"--executor", "slurm", "--slurm-partition", "p", "--slurm-time", "1 hour"}).find("--slurm-time"),
            std::string::npos);
  EXPECT_NE(refused({"--executor", "slurm", "--slurm-partition", "p", "--slurm-poll", "0"}).find("--slurm-poll"),
            std::string::npos);
  const auto o = parse_daemon_options({"--executor", "slurm", "--slurm-partition", "long", "--slurm-account", "grains",
                                       "--slurm-time", "2-00:00", "--slurm-arg", "--qos=low", "--slurm-arg", "-x"});
  EXPECT_EQ(o.service.executor.kind, chute::server::ExecutorOptions::Kind::slurm);
  EXPECT_EQ(o.service.executor.slurm.partition, "long");
  EXPECT_EQ(o.service.executor.slurm.account, "grains");
  EXPECT_EQ(o.service.executor.slurm.time_limit, "2-00:00");
  EXPECT_EQ(o.service.executor.slurm.sbatch_args, (std::vector<std::string>{"--qos=low", "-x"}));
  EXPECT_EQ(o.service.workers, 64) << "batch jobs followed at once by default";
  EXPECT_EQ(parse_daemon_options({}).service.executor.kind, chute::server::ExecutorOptions::Kind::local);
  EXPECT_EQ(parse_daemon_options({}).service.workers, 1);
}

TEST(SlurmOptions, ScontrolLineGivesStateReasonExitCodeAndRestarts) {
  const auto s = chute::server::parse_scontrol_job(
      "JobId=42 JobName=chute-ab UserId=root(0) Priority=1 JobState=PENDING Reason=BeginTime Dependency=(null) "
      "Requeue=1 Restarts=2 BatchFlag=1 ExitCode=0:15 RunTime=00:00:03");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, "PENDING");
  EXPECT_EQ(s->reason, "BeginTime");
  EXPECT_EQ(s->exit_code, "0:15");
  EXPECT_EQ(s->restarts, 2);
  EXPECT_FALSE(chute::server::parse_scontrol_job("slurm_load_jobs error: Invalid job id specified"));
  EXPECT_TRUE(chute::server::slurm_state_final("TIMEOUT"));
  EXPECT_FALSE(chute::server::slurm_state_final("RUNNING"));
}
