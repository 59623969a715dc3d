#pragma once
// Shared pieces of the checkpoint tests: a tiny chute spec, byte-wise comparison of run
// states, an observer that stops a run at a step, and per-test scratch directories.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "chute/io/checkpoint.hpp"
#include "chute/run/run.hpp"
#include "chute/run/run_state.hpp"
#include "chute/spec/spec.hpp"

namespace chute::testing {

/// 200 mobile grains between walls 4 d apart, soft (kn = 1e4, dt = 8e-4): spin-up until
/// t = 1 (step 1258), steady after two 0.5-long windows (t = 2, step 2516), sampling until
/// t = 3 (step 3773).
inline Spec tiny_chute(int threads) {
  Spec s;
  s.name = "ckpt_tiny";
  s.seed = 3;
  s.geometry.W = 4;
  s.geometry.Lx = 6;
  s.geometry.N = 200;
  s.material.kn = 1e4;
  s.protocol.t_start = 1.0;
  s.protocol.t_transient_max = 3.0;
  s.protocol.t_sample = 1.0;
  s.protocol.steady_window = 0.5;
  s.protocol.steady_tol = 0.9;
  // the bed is watched (its series is checkpointed) with tolerances as loose as the rest
  s.protocol.watch_bed = true;
  s.protocol.bed_z0_tol = 100;
  s.protocol.bed_nu_tol = 0.99;
  s.numerics.threads = threads;
  s.sampling.every = 10;
  return s;
}

// Scratch directories are removed when the test program ends, unless a test failed.
struct ScratchDirs {
  std::vector<std::filesystem::path> dirs;
  ~ScratchDirs() {
    if (!::testing::UnitTest::GetInstance()->Passed()) return;
    std::error_code ec;
    for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
  }
};
inline ScratchDirs& scratch_dirs() {
  static ScratchDirs s;
  return s;
}

/// A fresh directory under the system temp dir, named after the running test.
inline std::filesystem::path scratch_dir(const std::string& tag = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string("chute_ckpt_") + info->test_suite_name() + "_" + info->name() + tag + "_" +
                     std::to_string(getpid());
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  scratch_dirs().dirs.push_back(dir);
  return dir;
}

template <class V>
bool same_bytes(const V& a, const V& b) {
  using T = typename V::value_type;
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

/// Every array and scalar of two run states, compared as raw bytes (wall-clock time excepted).
/// An observer's state: same name, same arrays bit for bit, same counters.
inline void expect_identical(const ObserverState& a, const ObserverState& b) {
  EXPECT_EQ(a.name, b.name);
  ASSERT_EQ(a.arrays.size(), b.arrays.size()) << a.name;
  for (std::size_t k = 0; k < a.arrays.size(); ++k) {
    EXPECT_EQ(a.arrays[k].first, b.arrays[k].first);
    EXPECT_TRUE(same_bytes(a.arrays[k].second, b.arrays[k].second)) << a.name << " " << a.arrays[k].first;
  }
  EXPECT_EQ(a.counters, b.counters) << a.name;
}

/// The column `name` of an observer's state (the diagnostic series: t, ke_per_grain, ...).
inline const std::vector<double>& column(const ObserverState& s, const std::string& name) {
  for (const auto& [n, data] : s.arrays) {
    if (n == name) return data;
  }
  throw std::runtime_error("no column " + name + " in " + s.name);
}

inline void expect_identical(const RunState& a, const RunState& b) {
  const Particles& p = a.particles;
  const Particles& q = b.particles;
  EXPECT_EQ(p.n, q.n);
  EXPECT_EQ(p.n_frozen, q.n_frozen);
  const std::pair<const char*, std::pair<const GrainVector<double>*, const GrainVector<double>*>> arrays[] = {
      {"x", {&p.x, &q.x}}, {"y", {&p.y, &q.y}}, {"z", {&p.z, &q.z}},
      {"vx", {&p.vx, &q.vx}}, {"vy", {&p.vy, &q.vy}}, {"vz", {&p.vz, &q.vz}},
      {"wx", {&p.wx, &q.wx}}, {"wy", {&p.wy, &q.wy}}, {"wz", {&p.wz, &q.wz}},
      {"fx", {&p.fx, &q.fx}}, {"fy", {&p.fy, &q.fy}}, {"fz", {&p.fz, &q.fz}},
      {"tx", {&p.tx, &q.tx}}, {"ty", {&p.ty, &q.ty}}, {"tz", {&p.tz, &q.tz}},
      {"radius", {&p.radius, &q.radius}}, {"mass", {&p.mass, &q.mass}},
      {"inv_mass", {&p.inv_mass, &q.inv_mass}}, {"inv_inertia", {&p.inv_inertia, &q.inv_inertia}},
      {"ref_x", {&a.contacts.ref_x, &b.contacts.ref_x}},
      {"ref_y", {&a.contacts.ref_y, &b.contacts.ref_y}}, {"ref_z", {&a.contacts.ref_z, &b.contacts.ref_z}},
      {"wall lo_x", {&a.walls.lo_x, &b.walls.lo_x}}, {"wall lo_y", {&a.walls.lo_y, &b.walls.lo_y}},
      {"wall lo_z", {&a.walls.lo_z, &b.walls.lo_z}}, {"wall hi_x", {&a.walls.hi_x, &b.walls.hi_x}},
      {"wall hi_y", {&a.walls.hi_y, &b.walls.hi_y}}, {"wall hi_z", {&a.walls.hi_z, &b.walls.hi_z}},
  };
  for (const auto& [name, pair] : arrays) EXPECT_TRUE(same_bytes(*pair.first, *pair.second)) << name;
  EXPECT_TRUE(same_bytes(a.contacts.xi_x, b.contacts.xi_x)) << "xi_x";
  EXPECT_TRUE(same_bytes(a.contacts.xi_y, b.contacts.xi_y)) << "xi_y";
  EXPECT_TRUE(same_bytes(a.contacts.xi_z, b.contacts.xi_z)) << "xi_z";
  EXPECT_TRUE(same_bytes(p.image_x, q.image_x)) << "image_x";
  EXPECT_TRUE(same_bytes(a.contacts.offset, b.contacts.offset)) << "offset";
  EXPECT_TRUE(same_bytes(a.contacts.partner, b.contacts.partner)) << "partner";
  EXPECT_TRUE(same_bytes(a.contacts.part_begin, b.contacts.part_begin)) << "part_begin";
  EXPECT_EQ(a.contacts.builds, b.contacts.builds);
  EXPECT_TRUE(same_bits(a.contacts.skin, b.contacts.skin));
  EXPECT_TRUE(same_bits(a.time, b.time)) << a.time << " vs " << b.time;
  EXPECT_EQ(a.step, b.step);
  EXPECT_TRUE(same_bits(a.gravity, b.gravity));
  EXPECT_TRUE(same_bits(a.engine_dt, b.engine_dt));
  EXPECT_TRUE(same_bits(a.kn, b.kn));
  EXPECT_EQ(a.threads, b.threads);
  EXPECT_EQ(a.touching, b.touching);
  EXPECT_TRUE(same_bits(a.dt, b.dt));
  EXPECT_EQ(a.phase, b.phase);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.phase_start_step, b.phase_start_step);
  expect_identical(a.series, b.series);
  expect_identical(a.steady, b.steady);
  EXPECT_EQ(a.steps_run, b.steps_run);
  EXPECT_EQ(a.rng, b.rng);
  expect_identical(a.sampler, b.sampler);
}

/// Sets `flag` once the run has passed `step` (checked at every progress report; call
/// run.set_progress_interval(0) to get one every 64 steps).
class StopAfter : public RunObserver {
 public:
  StopAfter(std::uint64_t step, std::atomic<bool>& flag) : step_(step), flag_(flag) {}
  void on_progress(const Progress& p) override {
    if (p.step >= step_) flag_.store(true);
  }

 private:
  std::uint64_t step_;
  std::atomic<bool>& flag_;
};

/// A checkpointable observer: sums the mobile grains' vx at each sample and records the
/// kinetic energy of each series point (a growing array).
class Probe : public RunObserver, public Checkpointable {
 public:
  void on_sample(const Simulation& sim) override {
    const Particles& p = sim.particles();
    for (std::size_t i = p.n_frozen; i < p.n; ++i) sum_vx_[0] += p.vx[i];
    ++samples_;
  }
  void on_series(const SeriesPoint& pt) override { ke_.push_back(pt.ke_per_grain); }
  std::vector<StateArray> state_arrays() override { return {{"sum_vx", &sum_vx_}, {"ke", &ke_}}; }
  std::vector<StateInt> state_counters() override { return {{"samples", &samples_}}; }

  std::vector<double> sum_vx_ = {0.0};
  std::vector<double> ke_;
  std::int64_t samples_ = 0;
};

/// The step of the newest checkpoint file in `dir` (ckpt-<step>.h5), -1 when there is none:
/// how far a run in another process has come.
inline std::int64_t newest_checkpoint_step(const std::filesystem::path& dir) {
  std::int64_t newest = -1;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("ckpt-", 0) == 0 && name.size() == 5 + 20 + 3 && name.compare(25, 3, ".h5") == 0) {
      newest = std::max<std::int64_t>(newest, std::stoll(name.substr(5, 20)));
    }
  }
  return newest;
}

}  // namespace chute::testing
