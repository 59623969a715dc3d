// The job table as a fold over events: each lifecycle, and replay equal to the live fold.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "server/events.hpp"
#include "server/jobs.hpp"
#include "server/memory_store.hpp"

using namespace chute::server;
using chute::Phase;
using chute::Status;

namespace {

const std::string kSpec = R"({"name":"t","seed":3})";

// Events of one stream, numbered as a store would number them.
class Log {
 public:
  explicit Log(std::string stream) : stream_(std::move(stream)) {}
  Event add(const NewEvent& e) {
    ++version_;
    return Event{position_ += 10, stream_, version_, e.type, e.data, "2026-01-01T00:00:0" + std::to_string(version_ % 10) + ".000Z"};
  }

 private:
  std::string stream_;
  std::int64_t version_ = 0;
  std::int64_t position_ = 0;
};

Job fold(const std::string& id, const std::vector<NewEvent>& events) {
  Log log(id);
  JobTable t;
  for (const NewEvent& e : events) t.apply(log.add(e));
  return *t.find(id);
}

chute::Progress progress_at(double t, double fraction) {
  chute::Progress p{};
  p.phase = Phase::transient;
  p.t = t;
  p.t_target = 10;
  p.step = 100;
  p.fraction = fraction;
  p.steps_per_s = 5000;
  p.eta_s = 3;
  p.ke_per_grain = 0.25;
  p.q_star = 1.5;
  return p;
}

}  // namespace

TEST(JobFold, SubmittedCreatesAQueuedJobWithItsSpecAndPriority) {
  const Job j = fold("a", {ev::submitted(kSpec, 4, "k1")});
  EXPECT_EQ(j.id, "a");
  EXPECT_EQ(j.status, JobStatus::queued);
  EXPECT_EQ(j.priority, 4);
  EXPECT_EQ(j.key, "k1");
  EXPECT_EQ(nlohmann::json::parse(j.spec_json)["seed"], 3);
  EXPECT_EQ(j.version, 1);
  EXPECT_EQ(j.submit_position, 10);
  EXPECT_EQ(j.queue_position, 10);
  EXPECT_FALSE(j.submitted_at.empty());
}

TEST(JobFold, ARunFoldsProgressResultAndItsOutcome) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 2), ev::phase_changed(Phase::transient, {50, 1.0}),
                           ev::progress(progress_at(2.5, 0.25)), ev::steady_reached({80, 4.0}),
                           ev::checkpoint_written("ckpt-1.h5", {80, 4.0}, "abcd"),
                           ev::result_published("result.json", 123, "ff", false),
                           ev::finished(Status::steady, {120, 6.0})});
  EXPECT_EQ(j.status, JobStatus::completed);
  EXPECT_EQ(j.starts, 1);
  EXPECT_EQ(j.threads, 2);
  EXPECT_EQ(j.progress.step, 120u);
  EXPECT_DOUBLE_EQ(j.progress.t, 6.0);
  EXPECT_DOUBLE_EQ(j.progress.fraction, 1.0);
  EXPECT_DOUBLE_EQ(j.progress.ke_per_grain, 0.25);
  ASSERT_TRUE(j.steady_at);
  EXPECT_DOUBLE_EQ(*j.steady_at, 4.0);
  ASSERT_EQ(j.checkpoints.size(), 1u);
  EXPECT_EQ(j.checkpoints[0], (CheckpointRef{"ckpt-1.h5", 80, 4.0, "abcd"}));
  EXPECT_EQ(j.result_file, "result.json");
  EXPECT_FALSE(j.result_provisional);
  EXPECT_FALSE(j.finished_at.empty());
  EXPECT_TRUE(is_final(j.status));
  EXPECT_TRUE(has_final_result(j.status));
}

TEST(JobFold, PrunedCheckpointsLeaveTheListAndFailedWritesAreCounted) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1),
                           ev::checkpoint_written("ckpt-1.h5", {1, 0.1}, "a"),
                           ev::checkpoint_written("ckpt-2.h5", {2, 0.2}, "b"), ev::checkpoint_removed("ckpt-1.h5"),
                           ev::checkpoint_failed("ckpt-3.h5", "disk full")});
  ASSERT_EQ(j.checkpoints.size(), 1u);
  EXPECT_EQ(j.checkpoints[0].file, "ckpt-2.h5");
  EXPECT_EQ(j.checkpoint_failures, 1);
}

TEST(JobFold, EachRunOutcomeHasItsOwnStatus) {
  const std::pair<Status, JobStatus> outcomes[] = {{Status::steady, JobStatus::completed},
                                                   {Status::jammed, JobStatus::jammed},
                                                   {Status::not_steady, JobStatus::not_steady},
                                                   {Status::capped, JobStatus::capped},
                                                   {Status::failed, JobStatus::failed},
                                                   {Status::interrupted, JobStatus::cancelled}};
  for (const auto& [run_status, job_status] : outcomes) {
    const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::finished(run_status, {9, 1.0})});
    EXPECT_EQ(j.status, job_status) << chute::to_string(run_status);
  }
  const Job f = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::failed("energy is NaN", {9, 1.0})});
  EXPECT_EQ(f.status, JobStatus::failed);
  EXPECT_EQ(f.error, "energy is NaN");
}

TEST(JobFold, CancellingARunningJobPassesThroughCancelling) {
  const Job asked = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::cancel_requested()});
  EXPECT_EQ(asked.status, JobStatus::cancelling);
  EXPECT_TRUE(asked.cancel_requested);
  const Job done = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::cancel_requested(),
                              ev::result_published("result.json", 1, "x", true),
                              ev::finished(Status::interrupted, {30, 2.0})});
  EXPECT_EQ(done.status, JobStatus::cancelled);
  EXPECT_FALSE(done.cancel_requested);
  EXPECT_TRUE(done.result_provisional);
  EXPECT_EQ(done.progress.step, 30u);
}

TEST(JobFold, ACancelRequestedBeforeTheWorkerStartsSurvivesTheStart) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::cancel_requested(), ev::started(0, 1)});
  EXPECT_EQ(j.status, JobStatus::cancelling);
}

TEST(JobFold, AResumeRequestQueuesAgainAtTheBackAndTheResumeDropsTheOldResult) {
  Log log("a");
  JobTable t;
  for (const NewEvent& e : {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::cancel_requested(),
                            ev::result_published("result.json", 1, "x", true), ev::finished(Status::interrupted, {30, 2.0}),
                            ev::resume_requested()}) {
    t.apply(log.add(e));
  }
  const Job queued = *t.find("a");
  EXPECT_EQ(queued.status, JobStatus::queued);
  EXPECT_EQ(queued.queue_position, 60);
  EXPECT_TRUE(queued.result_file);
  t.apply(log.add(ev::resumed(1, 1, std::string("ckpt-30.h5"), {30, 2.0}, Phase::transient)));
  const Job running = *t.find("a");
  EXPECT_EQ(running.status, JobStatus::running);
  EXPECT_EQ(running.resumes, 1);
  EXPECT_EQ(running.starts, 1);
  EXPECT_FALSE(running.result_file);
  EXPECT_EQ(running.progress.phase, "transient");
  EXPECT_EQ(running.progress.step, 30u);
}

TEST(JobFold, ASuspendedJobIsQueuedAndKeepsItsPlace) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::suspended("crash_recovery")});
  EXPECT_EQ(j.status, JobStatus::queued);
  EXPECT_EQ(j.queue_position, 10);
  EXPECT_EQ(j.suspended_reason, "crash_recovery");
}

TEST(JobFold, IgnoresUnknownStreamsUnknownTypesAndUnreadableData) {
  JobTable t;
  t.apply(Event{1, "ghost", 1, "started", "{}", "t"});
  EXPECT_EQ(t.find("ghost"), nullptr);
  Log log("a");
  t.apply(log.add(ev::submitted(kSpec, 0, "k")));
  t.apply(log.add(NewEvent{"from_the_future", R"({"x":1})"}));
  t.apply(log.add(NewEvent{"progress", "not json"}));
  t.apply(log.add(NewEvent{"progress", R"({"t":"soon","fraction":0.5})"}));
  const Job& j = *t.find("a");
  EXPECT_EQ(j.status, JobStatus::queued);
  EXPECT_EQ(j.version, 4);
  EXPECT_DOUBLE_EQ(j.progress.fraction, 0.5);
  EXPECT_DOUBLE_EQ(j.progress.t, 0.0);
}

TEST(JobFold, FindsAJobByTheKeyOfItsSpec) {
  JobTable t;
  Log log("a");
  t.apply(log.add(ev::submitted(kSpec, 0, "key-a")));
  ASSERT_NE(t.find_by_key("key-a"), nullptr);
  EXPECT_EQ(t.find_by_key("key-a")->id, "a");
  EXPECT_EQ(t.find_by_key("key-b"), nullptr);
}

// Several interleaved job histories through a real store: the table folded event by
// event as they are appended equals the table replayed from the whole log.
TEST(JobFold, ReplayingTheLogRebuildsTheLiveTable) {
  MemoryEventStore store;
  JobTable live;
  auto append = [&](const std::string& id, const std::vector<NewEvent>& evs) {
    for (const Event& e : store.append(id, store.stream_version(id), evs)) live.apply(e);
  };
  append("a", {ev::submitted(kSpec, 0, "ka")});
  append("b", {ev::submitted(R"({"seed":4})", 2, "kb")});
  append("a", {ev::started(0, 1), ev::phase_changed(Phase::spinup, {0, 0.0})});
  append("c", {ev::submitted(R"({"seed":5})", 0, "kc")});
  append("c", {ev::cancel_requested(), ev::finished(Status::interrupted, {0, 0.0})});
  append("a", {ev::progress(progress_at(1.0, 0.1)), ev::result_published("result.json", 5, "s", false),
               ev::finished(Status::capped, {200, 3.0})});
  append("b", {ev::started(1, 1), ev::suspended("shutdown")});
  append("c", {ev::resume_requested()});
  append("b", {ev::resumed(0, 1, std::nullopt, {0, 0.0}, Phase::spinup)});

  const JobTable replayed = replay(store.read_all());
  EXPECT_TRUE(replayed == live);
  EXPECT_EQ(replayed.jobs().size(), 3u);
  EXPECT_EQ(replayed.position(), live.position());
  EXPECT_EQ(replayed.find("b")->status, JobStatus::running);
  EXPECT_EQ(replayed.find("c")->status, JobStatus::queued);
}

TEST(JobFold, ARejectedCheckpointLeavesTheListAndARewrittenFileIsListedOnce) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1),
                           ev::checkpoint_written("ckpt-0.h5", {0, 0.0}, "a"),
                           ev::checkpoint_written("ckpt-5.h5", {5, 0.5}, "b"), ev::suspended("shutdown"),
                           ev::checkpoint_rejected("ckpt-5.h5", "checksum mismatch"),
                           ev::checkpoint_rejected("ckpt-0.h5", "checksum mismatch"),
                           ev::resumed(0, 1, std::nullopt, {0, 0.0}, Phase::spinup),
                           ev::checkpoint_written("ckpt-0.h5", {0, 0.0}, "c")});
  ASSERT_EQ(j.checkpoints.size(), 1u);
  EXPECT_EQ(j.checkpoints[0].file, "ckpt-0.h5");
  EXPECT_EQ(j.checkpoints[0].checksum, "c");
  EXPECT_EQ(j.rejected_checkpoints.size(), 2u);
}

TEST(JobFold, TheSuspensionReasonClearsWhenTheJobRunsAgain) {
  const Job j = fold("a", {ev::submitted(kSpec, 0, "k"), ev::started(0, 1), ev::suspended("shutdown"),
                           ev::resumed(0, 1, std::string("ckpt-3.h5"), {3, 0.3}, Phase::spinup)});
  EXPECT_EQ(j.status, JobStatus::running);
  EXPECT_EQ(j.suspended_reason, "");
}
