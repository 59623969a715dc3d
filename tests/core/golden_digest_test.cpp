// Golden digests: a fixed small chute run, on one and on two threads, ends in a state and a
// result whose hash equals a committed value. Any change that alters a single bit of the
// trajectory or of the result fails here; such a change must update the values on purpose
// and say why in its commit message.
//
// What is hashed (FNV-1a 64, chained): positions, velocities and angular velocities of every
// grain, the grain–grain springs with the pair list that orders them, the sidewall springs,
// the step count and the time, and the result JSON with its "performance" object (wall-clock
// timings, lanes) removed.
//
// Builds and lanes. The same digests must come out of every way the contact law can run:
//   - four lanes (AVX2, chosen at run time where the CPU has it) and two lanes (SSE2): both
//     run in this executable, the engine test through EngineParams::wide_lanes;
//   - one lane: the build with -DCHUTE_SCALAR_PAIRS (compile time only).
// scripts/digest-builds.sh builds the scalar variant into build-scalar/ and runs this test
// there as well; the values below are the same for all of them.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chute/engine/simulation.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/run/run.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"

using namespace chute;

namespace {

// 400 grains, spin-up, transient, sampling: about 12,000 steps. The base is named: the
// digest predates geometry.base, whose default (the poured base) builds another scene.
constexpr const char* kGoldenSpec = R"({"seed": 7, "geometry": {"W": 5, "Lx": 6, "N": 400, "base": "lattice"}, "material": {"kn": 2e3},
    "protocol": {"t_start": 5, "theta": 30, "t_transient_max": 20, "t_sample": 5, "steady_window": 1,
                 "steady_tol": 0.3, "bed_z0_tol": 100, "bed_nu_tol": 0.99},
    "sampling": {"every": 20}})";

Spec golden_spec(int threads) {
  Spec s = parse_spec(kGoldenSpec);
  s.numerics.threads = threads;
  return s;
}

class Digest {
 public:
  template <class V>
  void add(const V& v) {
    mix(v.data(), v.size() * sizeof(v[0]));
  }
  void add(const std::string& s) { mix(s.data(), s.size()); }
  template <class T>
  void add_value(T v) {
    mix(&v, sizeof v);
  }
  std::string hex() const { return hex64(h_); }

 private:
  void mix(const void* data, std::size_t bytes) {
    const std::uint64_t part = fnv1a64(data, bytes);
    h_ = fnv1a64(&part, sizeof part) ^ (h_ * 0x100000001b3ULL);
  }
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

void add_state(Digest& d, const Simulation& sim) {
  const Particles& p = sim.particles();
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz}) d.add(*a);
  const NeighbourList& nl = sim.neighbours();
  d.add(nl.offset);
  d.add(nl.partner);
  for (const auto* a : {&nl.xi_x, &nl.xi_y, &nl.xi_z}) d.add(*a);
  const WallHistory& w = sim.wall_history();
  for (const auto* a : {&w.lo_x, &w.lo_y, &w.lo_z, &w.hi_x, &w.hi_y, &w.hi_z}) d.add(*a);
  d.add_value(sim.step_count());
  d.add_value(sim.time());
}

std::string state_digest(const Simulation& sim) {
  Digest d;
  add_state(d, sim);
  return d.hex();
}

/// The result document without what depends on the machine or the clock.
std::string result_digest(const nlohmann::json& result) {
  nlohmann::json r = result;
  r.erase("performance");
  Digest d;
  d.add(r.dump());
  return d.hex();
}

Simulation engine(const Spec& spec, bool wide_lanes) {
  ChuteScene scene = build_chute(spec);
  EngineParams ep = engine_params(spec, scene.box);
  ep.wide_lanes = wide_lanes;
  return Simulation(std::move(scene.particles), ep);
}

struct Golden {
  int threads;
  const char* engine;  // state after kEngineSteps steps of the bare engine
  const char* state;   // state at the end of the whole run
  const char* result;  // result JSON without "performance"
};

constexpr std::uint64_t kEngineSteps = 4000;

// Committed values (see the header for when and how to change them).
const Golden kGolden[] = {
    {1, "8e78463f8fc1e6a2", "06b0ec1e7f12d517", "d0d1b0c3099d20d4"},
    {2, "f8b70ca1b6fb1f06", "f7b3fbb1c907c3e1", "68833d24993e817d"},
};

}  // namespace

// The bare engine: the scene falling and landing on the base for kEngineSteps steps, four and
// two lanes at a time (each build's narrowest path in the one-lane build).
TEST(GoldenDigest, EngineStateMatchesTheCommittedDigestOnEveryLanePath) {
  for (const Golden& g : kGolden) {
    for (bool wide : {true, false}) {
      Simulation sim = engine(golden_spec(g.threads), wide);
      sim.run(kEngineSteps);
      ASSERT_GT(sim.contacts(), 0u);
      EXPECT_EQ(state_digest(sim), g.engine) << g.threads << " threads, " << sim.lanes() << " lanes";
    }
  }
}

// The whole protocol through Run: spin-up, transient, steady test, sampling, result document.
TEST(GoldenDigest, RunStateAndResultMatchTheCommittedDigests) {
  for (const Golden& g : kGolden) {
    chute::Run run(golden_spec(g.threads));
    const Status st = run.execute();
    ASSERT_EQ(st, Status::steady) << g.threads << " threads";
    EXPECT_EQ(state_digest(run.simulation()), g.state) << g.threads << " threads";
    EXPECT_EQ(result_digest(run.result()), g.result) << g.threads << " threads";
  }
}

// Checkpointing on a short schedule, twice per time unit, never changes the trajectory: the
// same digests as the run without it.
TEST(GoldenDigest, CheckpointingDoesNotChangeTheDigests) {
  for (const Golden& g : kGolden) {
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / ("chute-golden-" + std::to_string(g.threads) + "-" +
                                                  std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
    std::filesystem::remove_all(dir);
    chute::Run run(golden_spec(g.threads));
    CheckpointOptions opt = CheckpointOptions::from_spec(run.spec(), dir);
    opt.every_t = 0.5;
    opt.keep = 2;
    Checkpointer ck(run, opt);
    const Status st = run.execute();
    ASSERT_EQ(st, Status::steady);
    EXPECT_GT(ck.files_written(), 10u);
    EXPECT_EQ(state_digest(run.simulation()), g.state) << g.threads << " threads";
    EXPECT_EQ(result_digest(run.result()), g.result) << g.threads << " threads";
    std::filesystem::remove_all(dir);
  }
}
