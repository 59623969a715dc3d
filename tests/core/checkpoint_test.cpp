// Restart reproduces the run: a run stopped, written to a file, destroyed, read back and
// continued ends bit for bit where the uninterrupted run ends — in each protocol phase,
// with 1 and with 2 threads — and the Checkpointer's schedule never changes the trajectory.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/resource.h>

#include <csignal>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <tuple>

#include "checkpoint_support.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/measure/profiles.hpp"

using namespace chute;
using namespace chute::testing;
namespace fs = std::filesystem;

namespace {

// A run with a further checkpointed observer beside the Run's own profile sampler.
struct Observed {
  explicit Observed(const Spec& spec) : run(std::make_unique<Run>(spec)) { run->add_observer(&probe); }
  explicit Observed(std::unique_ptr<Run> restored) : run(std::move(restored)) { run->add_observer(&probe); }
  void add_sections(Checkpointer& ck) { ck.add_section("probe", probe); }
  void restore_sections(const Checkpoint& ck) { ck.restore("probe", probe); }

  std::unique_ptr<Run> run;
  Probe probe;
};

// The result document without its wall-clock fields.
nlohmann::json result_without_timing(const Run& run) {
  nlohmann::json j = run.result();
  j["performance"].erase("wall_s");
  j["performance"].erase("particle_steps_per_s");
  return j;
}

// the probes' state and the profile samplers' (also inside RunState) as raw bytes
void expect_same_observers(Observed& a, Observed& b) {
  const std::vector<ObserverState> sa = {save_state("profiles", a.run->sampler()), save_state("probe", a.probe)};
  const std::vector<ObserverState> sb = {save_state("profiles", b.run->sampler()), save_state("probe", b.probe)};
  for (std::size_t s = 0; s < sa.size(); ++s) {
    ASSERT_EQ(sa[s].arrays.size(), sb[s].arrays.size());
    for (std::size_t k = 0; k < sa[s].arrays.size(); ++k) {
      EXPECT_TRUE(same_bytes(sa[s].arrays[k].second, sb[s].arrays[k].second)) << sa[s].name << "/" << sa[s].arrays[k].first;
    }
    EXPECT_EQ(sa[s].counters, sb[s].counters) << sa[s].name;
  }
}

// the run, uninterrupted
std::unique_ptr<Observed> uninterrupted(const Spec& spec) {
  auto a = std::make_unique<Observed>(spec);
  a->run->execute();
  return a;
}

class ResumeInPhase : public ::testing::TestWithParam<std::tuple<int, Phase>> {};

}  // namespace

// Run A goes through the whole protocol; run B stops inside the phase, is written to a
// file and destroyed, then read back and run to the end: both end in the same bytes.
TEST_P(ResumeInPhase, ResumedRunIsBitIdenticalToTheUninterruptedOne) {
  const auto [threads, phase] = GetParam();
  const Spec spec = tiny_chute(threads);
  const std::uint64_t stop_step = phase == Phase::spinup ? 700 : phase == Phase::transient ? 1800 : 3000;
  const fs::path file = scratch_dir() / "b.h5";

  const auto a = uninterrupted(spec);
  ASSERT_EQ(a->run->status(), Status::steady);
  ASSERT_GT(a->run->sampler().samples(), 0);
  ASSERT_GT(a->probe.samples_, 0);

  {
    Observed b(spec);
    std::atomic<bool> stop{false};
    StopAfter stopper(stop_step, stop);
    b.run->add_observer(&stopper);
    b.run->set_progress_interval(0);
    ASSERT_EQ(b.run->execute(&stop), Status::interrupted);
    ASSERT_EQ(b.run->phase(), phase) << "stopped at step " << b.run->simulation().step_count();
    write_checkpoint(*b.run, file, {save_state("probe", b.probe)});
  }

  const Checkpoint ck = read_checkpoint(file, spec_hash(spec));
  EXPECT_EQ(ck.state.phase, phase);
  EXPECT_EQ(ck.state.status, Status::running);
  Observed b(ck.make_run());
  b.restore_sections(ck);
  EXPECT_EQ(b.run->simulation().step_count(), ck.state.step);
  EXPECT_EQ(b.run->execute(), Status::steady);

  expect_identical(a->run->export_state(), b.run->export_state());
  expect_same_observers(*a, b);
  EXPECT_EQ(result_without_timing(*a->run), result_without_timing(*b.run));
}

INSTANTIATE_TEST_SUITE_P(EachPhaseAndThreadCount, ResumeInPhase,
                         ::testing::Combine(::testing::Values(1, 2),
                                            ::testing::Values(Phase::spinup, Phase::transient, Phase::sampling)),
                         [](const auto& info) {
                           return std::string(to_string(std::get<1>(info.param))) + "_" +
                                  std::to_string(std::get<0>(info.param)) + "thread";
                         });

// Writing every 0.5 time units and every few milliseconds of wall time (each write stops
// and re-enters Run::execute) leaves the trajectory exactly as it was.
TEST(Checkpointer, FrequentCheckpointsDoNotChangeTheTrajectory) {
  Spec spec = tiny_chute(1);
  spec.checkpoint.every_t = 0.5;
  spec.checkpoint.every_wall_s = 0.002;
  spec.checkpoint.keep = 2;
  const fs::path dir = scratch_dir();
  const auto a = uninterrupted(spec);

  Observed b(spec);
  b.run->set_progress_interval(0);
  Checkpointer ck(*b.run, CheckpointOptions::from_spec(spec, dir));
  b.add_sections(ck);
  EXPECT_EQ(b.run->execute(), Status::steady);

  expect_identical(a->run->export_state(), b.run->export_state());
  expect_same_observers(*a, b);
  // start, 5 phase ends or schedule points at least, and the end
  EXPECT_GE(ck.files_written(), 7u);
  const auto held = list_checkpoints(dir);
  ASSERT_EQ(held.size(), 2u) << "keep = 2";
  EXPECT_EQ(held.front(), checkpoint_path(dir, b.run->simulation().step_count()));
  EXPECT_TRUE(fs::exists(dir / "spec.json"));
  EXPECT_EQ(spec_hash(*read_directory_spec(dir)), spec_hash(spec));
}

// A stop request (SIGTERM in the client) writes a checkpoint at the step where the run
// stopped; resuming the directory finishes the run exactly as if it had never stopped.
TEST(Checkpointer, StopRequestSavesAndResumeFinishesTheRun) {
  const Spec spec = tiny_chute(1);
  const fs::path dir = scratch_dir();
  const auto a = uninterrupted(spec);
  std::uint64_t stopped_at = 0;
  {
    Observed b(spec);
    std::atomic<bool> stop{false};
    StopAfter stopper(1500, stop);
    b.run->add_observer(&stopper);
    b.run->set_progress_interval(0);
    Checkpointer ck(*b.run, CheckpointOptions::from_spec(spec, dir));
    b.add_sections(ck);
    EXPECT_EQ(b.run->execute(&stop), Status::interrupted);
    stopped_at = b.run->simulation().step_count();
    ASSERT_TRUE(ck.last().has_value());
    EXPECT_EQ(ck.last()->step, stopped_at);
  }
  Resumed r = resume_from(dir);
  EXPECT_TRUE(r.rejected.empty());
  EXPECT_EQ(r.path, checkpoint_path(dir, stopped_at));
  Observed b(std::move(r.run));
  b.restore_sections(r.checkpoint);
  Checkpointer ck(*b.run, CheckpointOptions::from_spec(spec, dir));
  b.add_sections(ck);
  EXPECT_EQ(b.run->execute(), Status::steady);

  expect_identical(a->run->export_state(), b.run->export_state());
  expect_same_observers(*a, b);
  EXPECT_EQ(result_without_timing(*a->run), result_without_timing(*b.run));
}

// The newest file is damaged: resuming falls back to the one before, reports the damaged
// one with the check it failed and sets it aside.
TEST(Checkpointer, ResumeFallsBackPastADamagedNewestFile) {
  Spec spec = tiny_chute(1);
  spec.numerics.max_steps = 1500;
  spec.checkpoint.every_t = 0.5;
  const fs::path dir = scratch_dir();
  {
    chute::Run run(spec);
    Checkpointer ck(run, CheckpointOptions::from_spec(spec, dir));
    ASSERT_EQ(run.execute(), Status::capped);
  }
  const auto held = list_checkpoints(dir);
  ASSERT_GE(held.size(), 2u);
  fs::resize_file(held[0], fs::file_size(held[0]) / 2);

  Resumed r = resume_from(dir);
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].path, held[0]);
  EXPECT_NE(r.rejected[0].reason.find("truncated"), std::string::npos) << r.rejected[0].reason;
  EXPECT_EQ(r.path, held[1]);
  EXPECT_FALSE(fs::exists(held[0]));
  EXPECT_TRUE(fs::exists(held[0].string() + ".rejected"));
  EXPECT_EQ(r.run->execute(), Status::capped);
  EXPECT_EQ(r.run->simulation().step_count(), 1500u);
}

// A Checkpointer of `run` on `dir` is refused with a message that holds `why`.
static void expect_checkpointer_refused(chute::Run& run, const fs::path& dir, const std::string& why) {
  try {
    Checkpointer ck(run, CheckpointOptions::from_spec(run.spec(), dir));
    ADD_FAILURE() << "accepted " << dir << " (expected: " << why << ")";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
  }
}

// open_or_resume, the daemon's way to a job's Run: fresh in an empty directory; in one that
// holds checkpoints of the spec, continued from the newest; a directory of only another
// spec's files starts afresh and sets them aside.
TEST(Checkpointer, OpenOrResumeStartsFreshOrContinuesTheNewestFile) {
  Spec spec = tiny_chute(1);
  spec.numerics.max_steps = 300;
  const fs::path dir = scratch_dir();
  Resumed fresh = open_or_resume(spec, dir);
  ASSERT_TRUE(fresh.run);
  EXPECT_TRUE(fresh.path.empty());
  EXPECT_EQ(fresh.run->simulation().step_count(), 0u);
  {
    Checkpointer ck(*fresh.run, CheckpointOptions::from_spec(spec, dir));
    ASSERT_EQ(fresh.run->execute(), Status::capped);
  }
  Resumed again = open_or_resume(spec, dir);
  EXPECT_EQ(again.path, checkpoint_path(dir, 300));
  EXPECT_EQ(again.run->simulation().step_count(), 300u);
  EXPECT_TRUE(again.rejected.empty());

  Spec other = spec;
  other.seed = 9;
  Resumed elsewhere = open_or_resume(other, dir);
  EXPECT_TRUE(elsewhere.path.empty());
  EXPECT_EQ(elsewhere.run->simulation().step_count(), 0u);
  ASSERT_FALSE(elsewhere.rejected.empty());
  EXPECT_NE(elsewhere.rejected[0].reason.find("spec"), std::string::npos) << elsewhere.rejected[0].reason;
  EXPECT_TRUE(list_checkpoints(dir).empty());
}

TEST(Checkpointer, RefusesADirectoryOfAnotherSpec) {
  const fs::path dir = scratch_dir();
  Spec one = tiny_chute(1);
  one.numerics.max_steps = 10;
  {
    chute::Run run(one);
    Checkpointer ck(run, CheckpointOptions::from_spec(one, dir));
  }
  Spec other = one;
  other.seed = 4;
  chute::Run run(other);
  expect_checkpointer_refused(run, dir, "not of this run's spec");
}

TEST(Checkpointer, FreshRunRefusesADirectoryWithLaterCheckpoints) {
  Spec spec = tiny_chute(1);
  spec.numerics.max_steps = 200;
  const fs::path dir = scratch_dir();
  {
    chute::Run run(spec);
    Checkpointer ck(run, CheckpointOptions::from_spec(spec, dir));
    ASSERT_EQ(run.execute(), Status::capped);
  }
  chute::Run fresh(spec);
  expect_checkpointer_refused(fresh, dir, "later than this run's step 0");
}

// The partition count decides the summation order, so a restore keeps the count the file
// was written with even where the spec resolves to another (threads = 0 on a new machine).
TEST(Checkpointer, RestoreKeepsTheWrittenPartitionCount) {
  Spec two = tiny_chute(2);
  two.numerics.max_steps = 400;
  Spec one = two;
  one.numerics.threads = 1;
  const fs::path file = scratch_dir() / "t.h5";

  chute::Run a(two);
  a.execute();
  chute::Run b(two);
  std::atomic<bool> stop{false};
  StopAfter stopper(200, stop);
  b.add_observer(&stopper);
  b.set_progress_interval(0);
  ASSERT_EQ(b.execute(&stop), Status::interrupted);
  write_checkpoint(b.export_state(), one, file);

  const Checkpoint ck = read_checkpoint(file);
  EXPECT_EQ(ck.state.threads, 2);
  const auto c = ck.make_run();
  EXPECT_EQ(c->simulation().params().threads, 2);
  EXPECT_EQ(c->execute(), Status::capped);
  expect_identical(a.export_state(), c->export_state());
}

// A write that fails part-way (the file may grow no further, as on a full disk) leaves no
// HDF5 object open: before the fix the failed close kept the file open, and the library
// looped at exit ("HDF5: infinite loop closing library").
TEST(Checkpointer, AFailedWriteLeavesNoHdf5ObjectOpenAndNoTemporaryFile) {
  Spec spec = tiny_chute(1);
  chute::Run run(spec);
  const fs::path dir = scratch_dir();
  fs::create_directories(dir);
  const fs::path path = checkpoint_path(dir, 0);
  ASSERT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // a write past the limit fails with EFBIG
  rlimit small = old;
  small.rlim_cur = 4096;  // far below one checkpoint of 200 grains
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  bool threw = false;
  std::string what;
  try {
    write_checkpoint(run, path);
  } catch (const CheckpointError& e) {
    threw = true;
    what = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(threw);
  EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0) << what;
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
  // and the next write, with room again, succeeds
  EXPECT_NO_THROW(write_checkpoint(run, path));
  EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
}
