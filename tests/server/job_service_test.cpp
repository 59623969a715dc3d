// The job service in process: duplicate submissions, limits, the scheduler's order,
// cancel and resume, and recovery of the jobs a dead daemon left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "server/events.hpp"
#include "server/job_service.hpp"
#include "server/sqlite_store.hpp"
#include "server/job_specs.hpp"
#include "server/test_util.hpp"

using namespace chute::server;
using nlohmann::json;

namespace {

using chute::test::endless;
using chute::test::tiny;
using chute::test::wait_for;

class JobServiceTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobService> service(int workers, Limits limits = {}) {
    ServiceOptions o;
    o.data_dir = dir_.path();
    o.workers = workers;
    o.progress_event_s = 0.05;
    o.limits = limits;
    auto s = std::make_unique<JobService>(store_, o);
    s->start();
    return s;
  }
  JobStatus status(JobService& s, const std::string& id) { return s.get(id)->job.status; }
  std::vector<std::string> types(const std::string& id) {
    std::vector<std::string> out;
    for (const Event& e : store_.read_stream(id)) out.push_back(e.type);
    return out;
  }
  std::size_t count(const std::string& id, const char* type) {
    const auto t = types(id);
    return static_cast<std::size_t>(std::count(t.begin(), t.end(), type));
  }

  chute::test::TempDir dir_;
  SqliteEventStore store_{dir_.path() / "events.sqlite", Durability::normal};
};

}  // namespace

TEST_F(JobServiceTest, TheSameSpecAndSeedGiveTheSameJob) {
  auto svc = service(0);
  const SubmitOutcome first = svc->submit(tiny(1), 0);
  EXPECT_TRUE(first.created);
  // the same spec written out with its defaults is the same job
  const chute::Spec spelled = chute::parse_spec(
      R"({"name":"chute","seed":1,"geometry":{"W":3,"Lx":6,"N":150,"polydispersity":0.2},"material":{"kn":1e4,"en":0.88},
          "protocol":{"t_start":1,"t_transient_max":2,"t_sample":1,"steady_window":0.5},"numerics":{"threads":1,"max_steps":1500}})");
  const SubmitOutcome again = svc->submit(spelled, 7);
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.job.job.id, first.job.job.id);
  const SubmitOutcome other = svc->submit(tiny(2), 0);
  EXPECT_TRUE(other.created);
  EXPECT_NE(other.job.job.id, first.job.job.id);
  EXPECT_EQ(store_.read_all().size(), 2u);
  EXPECT_TRUE(chute::valid_job_id(first.job.job.id));
}

TEST_F(JobServiceTest, RefusesJobsPastItsLimitsNamingTheFieldAndStoresNothing) {
  Limits limits;
  limits.max_grains = 100;
  limits.max_sim_time = 3;
  limits.max_steps = 1000;
  auto svc = service(0, limits);
  auto field_of = [&](const chute::Spec& s) {
    try {
      svc->submit(s, 0);
    } catch (const ServiceError& e) {
      EXPECT_EQ(e.kind(), ErrorKind::invalid);
      EXPECT_EQ(e.code(), "limit_exceeded");
      return e.field();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(field_of(tiny()), "geometry.N");
  limits.max_grains = 1000;
  svc = service(0, limits);
  EXPECT_EQ(field_of(tiny()), "protocol");
  limits.max_sim_time = 100;
  svc = service(0, limits);
  EXPECT_EQ(field_of(tiny()), "numerics.max_steps");
  limits.max_steps = 100000;
  limits.max_checkpoints_kept = 2;
  svc = service(0, limits);
  EXPECT_EQ(field_of(tiny()), "checkpoint.keep");
  EXPECT_TRUE(store_.read_all().empty());
}

TEST_F(JobServiceTest, RunsAJobToItsPublishedResult) {
  auto svc = service(1);
  const std::string id = svc->submit(tiny(), 0).job.job.id;
  ASSERT_TRUE(wait_for([&] { return is_final(status(*svc, id)); }));
  const Job j = svc->get(id)->job;
  EXPECT_EQ(j.status, JobStatus::capped);
  EXPECT_EQ(j.starts, 1);
  EXPECT_EQ(j.threads, 1);
  EXPECT_EQ(j.progress.step, 1500u);
  EXPECT_GT(j.progress.ke_per_grain, 0.0);
  // capped before it could sample: the run itself calls its measurement provisional
  const ResultDocument doc = svc->profiles(id);
  EXPECT_TRUE(doc.provisional);
  const json r = json::parse(doc.json);
  EXPECT_EQ(r["job"], id);
  EXPECT_EQ(r["provisional"], true);
  EXPECT_EQ(r["status"], "capped");
  EXPECT_EQ(r["steps"], 1500);
  const auto t = types(id);
  EXPECT_EQ(t.front(), ev::kSubmitted);
  EXPECT_EQ(t[1], ev::kStarted);
  EXPECT_EQ(t[t.size() - 2], ev::kResultPublished);
  EXPECT_EQ(t.back(), ev::kCapped);
  EXPECT_TRUE(svc->table() == replay(store_.read_all()));
}

TEST_F(JobServiceTest, HigherPriorityRunsFirstAndEqualPrioritiesInSubmissionOrder) {
  std::vector<std::string> ids;
  {
    auto queue_only = service(0);
    const std::vector<std::pair<int, int>> seed_priority = {{1, 0}, {2, 5}, {3, 0}, {4, 5}};
    for (auto [seed, prio] : seed_priority) {
      ids.push_back(queue_only->submit(tiny(static_cast<std::uint64_t>(seed), 300), prio).job.job.id);
    }
  }
  auto svc = service(1);
  ASSERT_TRUE(wait_for([&] {
    return std::all_of(ids.begin(), ids.end(), [&](const std::string& id) { return is_final(status(*svc, id)); });
  }));
  std::vector<std::string> started;
  for (const Event& e : store_.read_all()) {
    if (e.type == ev::kStarted) started.push_back(e.stream);
  }
  EXPECT_EQ(started, (std::vector<std::string>{ids[1], ids[3], ids[0], ids[2]}));
}

TEST_F(JobServiceTest, CancelsAQueuedJobAtOnceAndRefusesToCancelItTwice) {
  auto svc = service(0);
  const std::string id = svc->submit(tiny(), 0).job.job.id;
  EXPECT_EQ(svc->cancel(id).job.status, JobStatus::cancelled);
  try {
    svc->cancel(id);
    FAIL() << "cancelled a cancelled job";
  } catch (const ServiceError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::conflict);
    EXPECT_EQ(e.code(), "invalid_transition");
  }
  EXPECT_EQ(svc->resume(id).job.status, JobStatus::queued);
  EXPECT_THROW(svc->resume(id), ServiceError);
  try {
    svc->profiles(id);
    FAIL() << "a queued job has profiles";
  } catch (const ServiceError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::not_ready);
  }
  EXPECT_THROW(svc->cancel("0123456789abcdef"), ServiceError);
}

TEST_F(JobServiceTest, CancelStopsARunningJobAndResumeContinuesIt) {
  auto svc = service(1);
  const std::string id = svc->submit(endless(), 0).job.job.id;
  ASSERT_TRUE(wait_for([&] { return svc->get(id)->job.progress.step > 0; }));
  const JobStatus asked = svc->cancel(id).job.status;
  EXPECT_TRUE(asked == JobStatus::cancelling || asked == JobStatus::cancelled);
  ASSERT_TRUE(wait_for([&] { return status(*svc, id) == JobStatus::cancelled; }, 10));
  const ResultDocument partial = svc->profiles(id);
  EXPECT_TRUE(partial.provisional);
  EXPECT_EQ(json::parse(partial.json)["provisional"], true);

  const std::uint64_t stopped_at = svc->get(id)->job.progress.step;
  ASSERT_FALSE(svc->get(id)->job.checkpoints.empty());
  EXPECT_EQ(svc->get(id)->job.checkpoints.back().step, stopped_at);
  const std::string final_checkpoint = svc->get(id)->job.checkpoints.back().file;

  EXPECT_EQ(svc->resume(id).job.status, JobStatus::queued);
  ASSERT_TRUE(wait_for([&] {
    const Job j = svc->get(id)->job;
    return j.status == JobStatus::running && j.resumes == 1;
  }));
  const auto log = store_.read_stream(id);
  const auto resumed = std::find_if(log.begin(), log.end(), [](const Event& e) { return e.type == ev::kResumed; });
  ASSERT_NE(resumed, log.end());
  const json from = json::parse(resumed->data);
  EXPECT_EQ(from["checkpoint"], final_checkpoint);
  EXPECT_EQ(from["step"], stopped_at);
  svc->shutdown();
  const Job after = svc->get(id)->job;
  EXPECT_EQ(after.status, JobStatus::queued);
  EXPECT_EQ(after.suspended_reason, "shutdown");
  EXPECT_EQ(after.starts, 1);
  EXPECT_EQ(count(id, ev::kCancelled), 1u);
}

TEST_F(JobServiceTest, AJobRunningWhenTheDaemonDiedIsResumedOnceAtTheNextStart) {
  std::string id;
  {
    auto queue_only = service(0);
    id = queue_only->submit(tiny(), 0).job.job.id;
  }
  store_.append(id, 1, {ev::started(0, 1), ev::phase_changed(chute::Phase::spinup, {0, 0.0})});  // then it died
  auto svc = service(1);
  ASSERT_TRUE(wait_for([&] { return is_final(status(*svc, id)); }));
  const Job j = svc->get(id)->job;
  EXPECT_EQ(j.status, JobStatus::capped);
  EXPECT_EQ(j.starts, 1);
  EXPECT_EQ(j.resumes, 1);
  EXPECT_EQ(count(id, ev::kSuspended), 1u);
  EXPECT_EQ(count(id, ev::kResultPublished), 1u);
  const auto t = types(id);
  EXPECT_EQ(t[3], ev::kSuspended);
  EXPECT_EQ(t[4], ev::kResumed);
}

TEST_F(JobServiceTest, AJobCancellingWhenTheDaemonDiedEndsCancelled) {
  std::string id;
  {
    auto queue_only = service(0);
    id = queue_only->submit(tiny(), 0).job.job.id;
  }
  store_.append(id, 1, {ev::started(0, 1), ev::cancel_requested()});
  auto svc = service(1);
  EXPECT_EQ(status(*svc, id), JobStatus::cancelled);
  EXPECT_EQ(count(id, ev::kStarted), 1u);
}

TEST_F(JobServiceTest, ListsNewestFirstWithAStatusFilterAndPages) {
  auto svc = service(0);
  std::vector<std::string> ids;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) ids.push_back(svc->submit(tiny(seed), 0).job.job.id);
  svc->cancel(ids[1]);
  const JobPage all = svc->list(std::nullopt, 0, 3);
  EXPECT_EQ(all.total, 5u);
  ASSERT_EQ(all.jobs.size(), 3u);
  EXPECT_EQ(all.jobs[0].job.id, ids[4]);
  EXPECT_EQ(all.jobs[2].job.id, ids[2]);
  EXPECT_EQ(svc->list(std::nullopt, 3, 3).jobs.size(), 2u);
  const JobPage cancelled = svc->list(JobStatus::cancelled, 0, 10);
  ASSERT_EQ(cancelled.total, 1u);
  EXPECT_EQ(cancelled.jobs[0].job.id, ids[1]);
}
