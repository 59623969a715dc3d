// Particles for ParaView: the XDMF sidecar of a checkpoint and of a trajectory, the
// trajectory observer (frames on schedule, resume = uninterrupted, no effect on the run, no
// allocation between frames), the spec field, and `chute snapshot`.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "chute/io/checkpoint.hpp"
#include "chute/io/trajectory.hpp"
#include "chute/io/xdmf.hpp"
#include "chute/spec/spec.hpp"
#include "core/allocation_counter.hpp"
#include "core/checkpoint_support.hpp"

namespace chute {
namespace {

namespace fs = std::filesystem;
using testing::scratch_dir;

// sets `flag` at the first step boundary at or after `step` (the run stops right there)
class StopAfter : public RunObserver {
 public:
  StopAfter(std::uint64_t step, std::atomic<bool>& flag) : step_(step), flag_(flag) {}
  void on_boundary(const Simulation& sim) override {
    if (sim.step_count() >= step_) flag_.store(true);
  }

 private:
  std::uint64_t step_;
  std::atomic<bool>& flag_;
};

// Drives `run` as a run that dies after its checkpoint: it stops at step 700, is checkpointed
// to `ck`, goes on and stops again at `dies_at`, where the test leaves it as a crash would.
class CheckpointThenDie {
 public:
  CheckpointThenDie(chute::Run& run, const fs::path& ck, std::uint64_t dies_at)
      : at_checkpoint_(700, stop_checkpoint_), at_death_(dies_at, stop_death_) {
    run.add_observer(&at_checkpoint_);
    EXPECT_EQ(run.execute(&stop_checkpoint_), Status::interrupted);
    write_checkpoint(run, ck);
    run.add_observer(&at_death_);
    EXPECT_EQ(run.execute(&stop_death_), Status::interrupted);
  }

 private:
  std::atomic<bool> stop_checkpoint_{false}, stop_death_{false};
  StopAfter at_checkpoint_, at_death_;
};

// the tiny chute, capped at 1600 steps (spin-up only: a second or two of CPU)
Spec short_chute() {
  Spec s = testing::tiny_chute(1);
  s.numerics.max_steps = 1600;
  return s;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// a whole dataset as raw bytes (any element type, read as stored)
std::vector<unsigned char> dataset_bytes(const fs::path& file, const std::string& path) {
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return {};
  hid_t ds = H5Dopen2(f, path.c_str(), H5P_DEFAULT);
  std::vector<unsigned char> out;
  if (ds >= 0) {
    hid_t type = H5Dget_type(ds);
    hid_t space = H5Dget_space(ds);
    out.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) * H5Tget_size(type));
    if (!out.empty() && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) out.clear();
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(ds);
  }
  H5Fclose(f);
  return out;
}

std::vector<std::int64_t> steps_of(const fs::path& file) {
  const auto b = dataset_bytes(file, "/particles/grains/position/step");
  std::vector<std::int64_t> s(b.size() / 8);
  if (!s.empty()) std::memcpy(s.data(), b.data(), b.size());
  return s;
}

TEST(XdmfSidecar, CheckpointSidecarReferencesItsGrainsWithoutHyperSlabs) {
  const fs::path dir = scratch_dir();
  chute::Run run(short_chute());
  run.execute();
  const fs::path ck = dir / "ckpt.h5";
  write_checkpoint(run, ck);
  const fs::path xmf = dir / "out" / "ckpt.xmf";
  fs::create_directories(xmf.parent_path());
  ASSERT_EQ(write_xdmf_sidecar(ck, xmf), 1u);
  const std::string doc = slurp(xmf);
  const std::string n = std::to_string(run.simulation().particles().n);
  EXPECT_NE(doc.find("TopologyType=\"Polyvertex\" NumberOfElements=\"" + n + "\""), std::string::npos) << doc;
  EXPECT_NE(doc.find("GeometryType=\"XYZ\""), std::string::npos);
  // the checkpoint's own H5MD arrays, named relative to the sidecar
  EXPECT_NE(doc.find("Dimensions=\"1 " + n + " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">../ckpt.h5:"
                     "/particles/grains/position/value"),
            std::string::npos)
      << doc;
  for (const char* a : {"\"radius\"", "\"velocity\"", "\"angular_velocity\"", "\"id\""}) {
    EXPECT_NE(doc.find(std::string("<Attribute Name=") + a), std::string::npos) << a;
  }
  EXPECT_EQ(doc.find("HyperSlab"), std::string::npos);
  EXPECT_EQ(count_of(doc, "<Grid "), 1u);
  // the checkpoint is untouched: still valid
  EXPECT_NO_THROW(read_checkpoint(ck));
}

TEST(XdmfSidecar, FileWithoutGrainsIsRefusedNamingTheDataset) {
  const fs::path dir = scratch_dir();
  const fs::path f = dir / "empty.h5";
  H5Fclose(H5Fcreate(f.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  try {
    describe_grains_file(f);
    FAIL() << "no error";
  } catch (const XdmfError& e) {
    EXPECT_NE(std::string(e.what()).find("/particles/grains/radius"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "text.h5") << "not hdf5";
  EXPECT_THROW(describe_grains_file(dir / "text.h5"), XdmfError);
}

TEST(Trajectory, FramesEveryKStepsAsH5mdSeriesWithTemporalSidecar) {
  const fs::path dir = scratch_dir();
  chute::Run run(short_chute());
  TrajectoryWriter w(run, dir / "t.traj.h5", 100);
  run.execute();
  ASSERT_TRUE(w.error().empty()) << w.error();
  EXPECT_EQ(w.frames(), 17u);  // steps 0, 100, ..., 1600
  const auto steps = steps_of(dir / "t.traj.h5");
  ASSERT_EQ(steps.size(), 17u);
  for (std::size_t k = 0; k < steps.size(); ++k) EXPECT_EQ(steps[k], static_cast<std::int64_t>(100 * k));
  const std::size_t n = run.simulation().particles().n;
  // the last frame holds the final state, bit for bit
  const auto all = dataset_bytes(dir / "t.traj.h5", "/particles/grains/position/value");
  ASSERT_EQ(all.size(), 17 * n * 3 * sizeof(double));
  const auto view = dataset_bytes(dir / "t.traj.h5", trajectory_frame_path(16, "position"));
  ASSERT_EQ(view.size(), n * 3 * sizeof(double));
  EXPECT_EQ(std::memcmp(view.data(), all.data() + 16 * n * 3 * sizeof(double), view.size()), 0)
      << "the frame view is row 16 of the series";
  const Particles& p = run.simulation().particles();
  double last[3];
  std::memcpy(last, view.data() + 3 * (n - 1) * sizeof(double), sizeof last);
  EXPECT_EQ(last[0], p.x[n - 1]);
  EXPECT_EQ(last[1], p.y[n - 1]);
  EXPECT_EQ(last[2], p.z[n - 1]);
  const std::string doc = slurp(dir / "t.traj.xmf");
  EXPECT_NE(doc.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_EQ(count_of(doc, "<Time Value="), 17u);
  EXPECT_EQ(doc.find("HyperSlab"), std::string::npos);
  // the sidecar the snapshot command writes for it is the same document
  ASSERT_EQ(write_xdmf_sidecar(dir / "t.traj.h5", dir / "again.xmf"), 17u);
  EXPECT_EQ(slurp(dir / "again.xmf"), doc);
}

TEST(Trajectory, WritingItDoesNotChangeTheRun) {
  const fs::path dir = scratch_dir();
  chute::Run plain(short_chute());
  plain.execute();
  chute::Run traced(short_chute());
  TrajectoryWriter w(traced, dir / "t.h5", 37);  // boundaries the run would not have had
  traced.execute();
  EXPECT_GT(w.frames(), 40u);
  testing::expect_identical(plain.export_state(), traced.export_state());
}

TEST(Trajectory, ResumedRunHasTheTrajectoryOfAnUninterruptedOne) {
  const fs::path dir = scratch_dir();
  chute::Run whole(short_chute());
  TrajectoryWriter wa(whole, dir / "whole.h5", 100);
  whole.execute();

  const fs::path file = dir / "resumed.h5";
  const fs::path ck = dir / "ckpt.h5";
  {
    chute::Run first(short_chute());
    first.set_progress_interval(0);
    TrajectoryWriter wb(first, file, 100);
    // the run goes on past its checkpoint and dies there: those frames must go
    const CheckpointThenDie died(first, ck, 1200);
    ASSERT_GT(wb.frames(), 12u);
  }
  const Checkpoint c = read_checkpoint(ck);
  const auto resumed = c.make_run();
  ASSERT_EQ(resumed->simulation().step_count(), 700u);
  TrajectoryWriter wc(*resumed, file, 100);
  EXPECT_TRUE(wc.recovery().empty()) << wc.recovery();
  EXPECT_EQ(wc.frames(), 8u) << "frames 0..700 kept, the later ones dropped";
  resumed->execute();
  EXPECT_EQ(wc.frames(), 17u);
  for (const char* path : {"/particles/grains/position/step", "/particles/grains/position/time",
                           "/particles/grains/position/value", "/particles/grains/velocity/value",
                           "/particles/grains/angular_velocity/value", "/particles/grains/radius"}) {
    const auto a = dataset_bytes(dir / "whole.h5", path);
    const auto b = dataset_bytes(file, path);
    EXPECT_FALSE(a.empty()) << path;
    EXPECT_TRUE(a == b) << path;
  }
  std::string doc = slurp(dir / "resumed.xmf");
  for (std::size_t at = doc.find("resumed.h5:"); at != std::string::npos; at = doc.find("resumed.h5:", at)) {
    doc.replace(at, 10, "whole.h5");
  }
  EXPECT_EQ(doc, slurp(dir / "whole.xmf")) << "the same sidecar but for the file's name";
}

// copies the trajectory file as it is on disk (flushed, still open) at given steps
class CopyFileAt : public RunObserver {
 public:
  CopyFileAt(fs::path file, std::vector<std::pair<std::uint64_t, fs::path>> at) : file_(std::move(file)), at_(std::move(at)) {}
  void on_boundary(const Simulation& sim) override {
    for (const auto& [step, to] : at_) {
      if (sim.step_count() == step) fs::copy_file(file_, to, fs::copy_options::overwrite_existing);
    }
  }

 private:
  fs::path file_;
  std::vector<std::pair<std::uint64_t, fs::path>> at_;
};

std::vector<unsigned char> file_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void put_bytes(const fs::path& p, const std::vector<unsigned char>& b) {
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(b.data()),
                                                             static_cast<std::streamsize>(b.size()));
}

// A trajectory torn as a kill in the middle of a frame's flush leaves it: the file of frame
// 1200 (flushed) with some of the writes of the next frame's flush (1300) on it — the
// first j of those writes in file order for even j, the last j for odd j, every single
// one alone — or cut short at a range of lengths. The run resumed from its checkpoint at step 700 must not crash (each
// case runs in a child process so that a crash is a failure, not the end of the test); it
// keeps frames 0..700 as they were, or, when the file cannot be read, sets it aside as
// .rejected, says so and begins a new trajectory at 700.
TEST(Trajectory, ResumeFromATornFileNeverCrashesAndKeepsTheFramesUpToTheCheckpoint) {
  const fs::path dir = scratch_dir();
  {  // the uninterrupted trajectory, to step 800
    chute::Run whole(short_chute());
    TrajectoryWriter wa(whole, dir / "whole.h5", 100);
    std::atomic<bool> stop{false};
    StopAfter at800(800, stop);
    whole.add_observer(&at800);
    whole.execute(&stop);
  }

  const fs::path file = dir / "live.h5";
  const fs::path ck = dir / "ckpt.h5";
  {
    chute::Run first(short_chute());
    first.set_progress_interval(0);
    TrajectoryWriter wb(first, file, 100);
    CopyFileAt copies(file, {{1200, dir / "a.h5"}, {1300, dir / "b.h5"}});
    CopyFileAt journal(TrajectoryWriter::journal_path(file), {{1300, dir / "b.journal"}});
    first.add_observer(&copies);
    first.add_observer(&journal);
    const CheckpointThenDie died(first, ck, 1300);
  }
  const auto a = file_bytes(dir / "a.h5");
  const auto b = file_bytes(dir / "b.h5");
  ASSERT_FALSE(a.empty());
  ASSERT_GT(b.size(), a.size()) << "frame 1300 adds to the file";
  // the writes of frame 1300's flush: the byte ranges where b differs from a (close ones merged)
  std::vector<std::pair<std::size_t, std::size_t>> writes;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (i < a.size() && a[i] == b[i]) continue;
    if (!writes.empty() && i - writes.back().second < 16) writes.back().second = i + 1;
    else writes.emplace_back(i, i + 1);
  }
  ASSERT_FALSE(writes.empty());
  auto torn = [&](std::size_t from, std::size_t to) {  // a with writes [from, to) of b
    std::vector<unsigned char> t = a;
    for (std::size_t w = from; w < to; ++w) {
      if (t.size() < writes[w].second) t.resize(writes[w].second, 0);
      std::copy(b.begin() + static_cast<std::ptrdiff_t>(writes[w].first),
                b.begin() + static_cast<std::ptrdiff_t>(writes[w].second),
                t.begin() + static_cast<std::ptrdiff_t>(writes[w].first));
    }
    return t;
  };
  std::vector<std::pair<std::string, std::vector<unsigned char>>> cases;
  for (std::size_t j = 0; j <= writes.size(); ++j) {
    if (j % 2 == 0) cases.emplace_back("the first " + std::to_string(j) + " writes", torn(0, j));
    if (j % 2 == 1 && j < writes.size()) cases.emplace_back("the last " + std::to_string(j) + " writes", torn(writes.size() - j, writes.size()));
  }
  for (std::size_t w = 0; w < writes.size(); ++w) cases.emplace_back("write " + std::to_string(w) + " alone", torn(w, w + 1));
  for (int eighth = 0; eighth < 8; ++eighth) {
    const std::size_t len = b.size() * static_cast<std::size_t>(eighth) / 8;
    cases.emplace_back("cut to " + std::to_string(len) + " bytes", std::vector<unsigned char>(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(len)));
  }

  const auto expected_steps = steps_of(dir / "whole.h5");  // 0, 100, ..., 800
  ASSERT_EQ(expected_steps.size(), 9u);
  const std::size_t frame_bytes = dataset_bytes(dir / "whole.h5", "/particles/grains/position/value").size() / 9;
  const std::size_t grains = frame_bytes / (3 * sizeof(double));
  // resumes from the checkpoint with `bytes` as the trajectory (and `journal` as its journal
  // when not empty); 0: all frames up to the checkpoint kept, 1: set aside, -1: failed
  auto resume_on = [&](const std::vector<unsigned char>& bytes, const std::vector<unsigned char>& journal) {
    const fs::path t = dir / "t.h5";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().filename().string().rfind("t.h5", 0) == 0) fs::remove(e.path(), ec);
    }
    put_bytes(t, bytes);
    if (!journal.empty()) put_bytes(TrajectoryWriter::journal_path(t), journal);
    std::fflush(nullptr);
    const pid_t pid = fork();
    EXPECT_GE(pid, 0);
    if (pid == 0) {  // the resume, to step 800 (one frame more)
      int rc = 0;
      try {
        const Checkpoint c = read_checkpoint(ck);
        const auto resumed = c.make_run();
        TrajectoryWriter w(*resumed, t, 100);
        std::atomic<bool> stop{false};
        StopAfter at(800, stop);
        resumed->add_observer(&at);
        resumed->execute(&stop);
        std::ofstream(dir / "t.h5.recovery") << w.recovery();
        rc = w.error().empty() ? 0 : 3;
      } catch (const std::exception& e) {
        std::ofstream(dir / "t.h5.recovery") << e.what();
        rc = 4;
      }
      H5close();  // what the library does at exit: close whatever is still open
      std::_Exit(rc);
    }
    int st = 0;
    waitpid(pid, &st, 0);
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
      ADD_FAILURE() << (WIFSIGNALED(st) ? "the resume died of signal " + std::to_string(WTERMSIG(st))
                        : WEXITSTATUS(st) == 3 ? "no frame could be written after the resume"
                                               : "the resume failed: " + slurp(dir / "t.h5.recovery"));
      return -1;
    }
    const std::string recovery = slurp(dir / "t.h5.recovery");
    const auto steps = steps_of(t);
    // the frames kept before the checkpoint, then 700 and 800 written by the resumed run
    std::size_t kept = expected_steps.size();
    if (fs::exists(dir / "t.h5.rejected")) {
      EXPECT_NE(recovery.find("set aside"), std::string::npos) << recovery;
      EXPECT_GE(steps.size(), 2u);
      kept = steps.size() >= 2 ? steps.size() - 2 : 0;
      EXPECT_EQ(std::vector<std::int64_t>(steps.end() - std::min<std::ptrdiff_t>(2, steps.size()), steps.end()),
                (std::vector<std::int64_t>{700, 800}));
    } else {
      EXPECT_TRUE(recovery.empty()) << recovery;
      EXPECT_EQ(steps, expected_steps);
    }
    for (std::size_t k = 0; k < kept && k < steps.size(); ++k) EXPECT_EQ(steps[k], expected_steps[k]);
    for (const char* path : {"/particles/grains/position/value", "/particles/grains/velocity/value",
                             "/particles/grains/angular_velocity/value"}) {
      const auto want = dataset_bytes(dir / "whole.h5", path);
      const auto got = dataset_bytes(t, path);
      // rows 0..kept-1 as in the uninterrupted file, then its rows of steps 700 and 800
      std::vector<unsigned char> expect(want.begin(), want.begin() + static_cast<std::ptrdiff_t>(frame_bytes * std::min<std::size_t>(kept, 9)));
      if (kept < 9) expect.insert(expect.end(), want.end() - static_cast<std::ptrdiff_t>(2 * frame_bytes), want.end());
      EXPECT_TRUE(got == expect) << path;
    }
    return fs::exists(dir / "t.h5.rejected") ? 1 : 0;
  };

  int recovered = 0, set_aside = 0, failed = 0;
  for (const auto& [what, bytes] : cases) {
    SCOPED_TRACE(what + " of " + std::to_string(writes.size()) + " (" + std::to_string(bytes.size()) + " bytes)");
    const int r = resume_on(bytes, {});
    (r == 0 ? recovered : r == 1 ? set_aside : failed) += 1;
  }
  std::printf("torn trajectories without their journal: %zu cases over %zu writes: %d recovered, %d set aside, %d failed\n",
              cases.size(), writes.size(), recovered, set_aside, failed);
  EXPECT_GT(recovered, 0);
  EXPECT_EQ(failed, 0);

  // with the journal (as the kill left it, or cut short anywhere past the checkpoint's
  // frame) every frame up to the checkpoint comes back, whatever state the file is in
  const auto journal = file_bytes(dir / "b.journal");
  const std::size_t record = 8 * (2 + 9 * grains + 1);
  ASSERT_EQ(journal.size(), 32 + 14 * record) << "a header and frames 0..1300";
  for (std::size_t c = 0; c < cases.size(); c += 7) {
    SCOPED_TRACE(cases[c].first + ", with its journal");
    EXPECT_EQ(resume_on(cases[c].second, journal), 0);
  }
  for (std::size_t cut : {32 + 8 * record, 32 + 8 * record + 17, 32 + 12 * record + record / 2, journal.size() - 1}) {
    SCOPED_TRACE("the file cut to half, its journal to " + std::to_string(cut) + " bytes");
    EXPECT_EQ(resume_on(std::vector<unsigned char>(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(b.size() / 2)),
                        std::vector<unsigned char>(journal.begin(), journal.begin() + static_cast<std::ptrdiff_t>(cut))),
              0);
  }
  // a journal cut before the checkpoint's frames: the file, if readable, still serves
  SCOPED_TRACE("a journal cut to frame 3, the file as it was at frame 1200");
  EXPECT_EQ(resume_on(a, std::vector<unsigned char>(journal.begin(), journal.begin() + static_cast<std::ptrdiff_t>(32 + 3 * record))), 0);
}

TEST(Trajectory, FileOfAnotherSpecIsSetAsideOnResume) {
  const fs::path dir = scratch_dir();
  Spec other = short_chute();
  other.seed = 4;
  {
    chute::Run r(other);
    TrajectoryWriter w(r, dir / "t.h5", 100);
    r.execute();
  }
  chute::Run first(short_chute());
  first.set_progress_interval(0);
  std::atomic<bool> stop{false};
  StopAfter at300(300, stop);
  first.add_observer(&at300);
  first.execute(&stop);
  const fs::path ck = dir / "ckpt.h5";
  write_checkpoint(first, ck);
  const auto resumed = read_checkpoint(ck).make_run();
  TrajectoryWriter w(*resumed, dir / "t.h5", 100);
  EXPECT_NE(w.recovery().find("another spec"), std::string::npos) << w.recovery();
  EXPECT_TRUE(fs::exists(dir / "t.h5.rejected"));
  EXPECT_EQ(w.frames(), 0u);
}

TEST(Trajectory, NoAllocationBetweenFramesAndFrameWriteCost) {
  const fs::path dir = scratch_dir();
  chute::Run run(short_chute());
  run.set_progress_interval(0);
  TrajectoryWriter w(run, dir / "t.h5", 200);
  std::atomic<bool> stop{false};
  StopAfter at(900, stop);
  run.add_observer(&at);
  run.execute(&stop);
  const Simulation& sim = run.simulation();
  ASSERT_NE(sim.step_count() % 200, 0u) << "the probe needs a step without a frame";
  const long before = g_allocations.load();
  for (int i = 0; i < 100; ++i) {
    w.on_boundary(sim);
    (void)w.next_boundary(sim.step_count());
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "a boundary without a frame allocates nothing";
  EXPECT_EQ(w.frames(), 5u);  // 0, 200, ..., 800
  // the cost of one frame of this run's grains (reported, bounded loosely for a loaded machine)
  run.execute();  // to step 1600: frames 1000 .. 1600
  EXPECT_EQ(w.frames(), 9u);
  chute::Run big(short_chute());
  TrajectoryWriter wb(big, dir / "cost.h5", 1);  // step 0 only, written at the first boundary
  big.set_progress_interval(1e9);
  const long a0 = g_allocations.load();
  const auto t1 = std::chrono::steady_clock::now();
  wb.on_boundary(big.simulation());
  const auto t2 = std::chrono::steady_clock::now();
  const long frame_allocations = g_allocations.load() - a0;
  const double ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
  std::printf("one frame of %zu grains: %.3f ms, %ld allocations\n", big.simulation().particles().n, ms,
              frame_allocations);
  EXPECT_EQ(wb.frames(), 1u);
  EXPECT_LT(ms, 1000.0);
}

TEST(SnapshotSpec, SnapshotEveryIsValidatedAndKeepsOtherSpecsIdentity) {
  const std::string base = R"({"name": "x", "geometry": {"W": 4, "Lx": 6, "N": 200}, "sampling": {"every": 10)";
  try {
    parse_spec(base + R"(, "snapshot_every": -5}})");
    FAIL() << "accepted a negative snapshot_every";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("sampling.snapshot_every"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_spec(base + R"(, "snapshot_every": 2.5}})"), SpecError);
  const Spec off = parse_spec(base + "}}");
  EXPECT_EQ(off.sampling.snapshot_every, 0);
  EXPECT_EQ(spec_to_json(off).find("snapshot_every"), std::string::npos) << "absent unless asked for";
  const Spec on = parse_spec(base + R"(, "snapshot_every": 250}})");
  EXPECT_EQ(on.sampling.snapshot_every, 250);
  EXPECT_EQ(parse_spec(spec_to_json(on)).sampling.snapshot_every, 250) << "round trip";
}

int run_cli(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(CHUTE_CLI) + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(SnapshotCommand, WritesSidecarsForACheckpointDirectoryAndRefusesAResult) {
  const fs::path dir = scratch_dir();
  const fs::path spec = dir / "spec.json";
  std::ofstream(spec) << R"({"name": "snap", "seed": 3, "geometry": {"W": 4, "Lx": 6, "N": 200},
    "material": {"kn": 1e4}, "protocol": {"t_start": 1, "t_transient_max": 3, "t_sample": 1,
    "steady_window": 0.5, "steady_tol": 0.9}, "numerics": {"threads": 1, "max_steps": 600},
    "sampling": {"every": 10, "snapshot_every": 200}})";
  const fs::path ck = dir / "ck";
  ASSERT_EQ(run_cli("run " + spec.string() + " --quiet --checkpoint-dir " + ck.string() + " -o " + (dir / "r.json").string(),
                    dir / "run.log"),
            0)
      << slurp(dir / "run.log");
  ASSERT_TRUE(fs::exists(ck / "trajectory.h5")) << "snapshot_every puts the trajectory in the checkpoint dir";
  EXPECT_EQ(steps_of(ck / "trajectory.h5"), (std::vector<std::int64_t>{0, 200, 400, 600}));
  EXPECT_TRUE(fs::exists(ck / "trajectory.xmf"));
  const fs::path out = dir / "view";
  ASSERT_EQ(run_cli("snapshot " + ck.string() + " -o " + out.string(), dir / "snap.log"), 0) << slurp(dir / "snap.log");
  std::size_t ckpts = 0;
  for (const auto& e : fs::directory_iterator(ck)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("ckpt-", 0) != 0 || e.path().extension() != ".h5") continue;
    ++ckpts;
    const fs::path xmf = out / sidecar_path(e.path().filename());
    ASSERT_TRUE(fs::exists(xmf)) << xmf;
    EXPECT_NE(slurp(xmf).find("../ck/" + name + ":/particles/grains/position/value"), std::string::npos);
  }
  EXPECT_GE(ckpts, 1u);
  EXPECT_EQ(count_of(slurp(out / "trajectory.xmf"), "<Time Value="), 4u);
  EXPECT_EQ(run_cli("snapshot " + (dir / "r.json").string() + " -o " + out.string(), dir / "bad.log"), 11);
  EXPECT_NE(slurp(dir / "bad.log").find("holds profiles, not grains"), std::string::npos) << slurp(dir / "bad.log");
  EXPECT_EQ(run_cli("snapshot " + (dir / "r.json").string(), dir / "usage.log"), 2);
}

}  // namespace
}  // namespace chute

namespace chute {
namespace {

// `chute run --checkpoint-dir` with a trajectory, killed with SIGKILL part-way, then
// `chute resume`: the trajectory is the one of a run never killed.
TEST(Trajectory, KilledAndResumedCliRunHasTheUninterruptedTrajectory) {
  const fs::path dir = scratch_dir();
  const fs::path spec = dir / "spec.json";
  std::ofstream(spec) << R"({"name": "traj_kill", "seed": 3,
    "geometry": {"W": 4, "Lx": 6, "N": 200}, "material": {"kn": 1e4},
    "protocol": {"t_start": 1, "t_transient_max": 3, "t_sample": 2, "steady_window": 0.5, "steady_tol": 0.9},
    "numerics": {"threads": 1, "max_steps": 2500}, "sampling": {"every": 10, "snapshot_every": 50},
    "checkpoint": {"every_t": 0.25, "every_wall_s": 0.01, "keep": 3}})";
  ASSERT_EQ(run_cli("run " + spec.string() + " --quiet --checkpoint-dir " + (dir / "whole").string() + " -o " +
                        (dir / "whole.json").string(),
                    dir / "whole.log"),
            0)
      << slurp(dir / "whole.log");
  // each run is killed once its newest checkpoint is at or past a step (of 2500), with
  // frames in the file and a checkpoint to resume from: a kill lands between checkpoints,
  // often in the middle of a frame (a frame every 50 steps, a checkpoint every 10 ms)
  int killed = 0, resumes = 0;
  for (int at_step : {150, 900, 1800}) {
    const fs::path ck = dir / ("killed" + std::to_string(at_step));
    const std::string cmd = "exec " + std::string(CHUTE_CLI) + " run " + spec.string() + " --quiet --checkpoint-dir " +
                            ck.string() + " -o " + (dir / "k.json").string() + " > /dev/null 2>&1";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    int st = 0;
    bool ended = false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
    while (testing::newest_checkpoint_step(ck) < at_step && !(ended = waitpid(pid, &st, WNOHANG) == pid) &&
           std::chrono::steady_clock::now() < deadline) {
      usleep(200);
    }
    ASSERT_FALSE(ended) << "the run ended before its checkpoint at step " << at_step;
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    if (WIFSIGNALED(st)) ++killed;
    // killed before its first checkpoint: there is nothing to resume from (resume exits 11)
    bool checkpointed = false;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(ck, ec)) {
      const std::string n = e.path().filename().string();
      checkpointed = checkpointed || (n.rfind("ckpt-", 0) == 0 && e.path().extension() == ".h5");
    }
    if (!fs::exists(ck / "trajectory.h5") || !checkpointed) continue;
    const int resumed = run_cli("resume " + ck.string() + " --quiet -o " + (dir / "k.json").string(), dir / "resume.log");
    ASSERT_EQ(resumed, 0) << slurp(dir / "resume.log");
    ++resumes;
    // a kill in the middle of a frame's flush may tear the HDF5 file; the journal still
    // holds every frame up to the checkpoint, so nothing is set aside and nothing is lost
    EXPECT_FALSE(fs::exists(ck / "trajectory.h5.rejected")) << slurp(dir / "resume.log");
    EXPECT_EQ(slurp(dir / "resume.log").find("trajectory"), std::string::npos) << slurp(dir / "resume.log");
    for (const char* path : {"/particles/grains/position/step", "/particles/grains/position/value",
                             "/particles/grains/velocity/value", "/particles/grains/angular_velocity/value"}) {
      const auto a = dataset_bytes(dir / "whole" / "trajectory.h5", path);
      EXPECT_FALSE(a.empty());
      EXPECT_TRUE(a == dataset_bytes(ck / "trajectory.h5", path)) << path << " after a kill past step " << at_step;
    }
    EXPECT_EQ(steps_of(ck / "trajectory.h5").size(), 51u);  // steps 0, 50, ..., 2500
    EXPECT_FALSE(fs::exists(TrajectoryWriter::journal_path(ck / "trajectory.h5"))) << "a finished run drops its journal";
  }
  std::printf("%d of 3 runs killed while they ran, %d resumed from a checkpoint\n", killed, resumes);
  EXPECT_GE(killed, 2) << "too few runs were killed while they ran";
  EXPECT_GE(resumes, 2) << "too few killed runs were resumed";
}

}  // namespace
}  // namespace chute
