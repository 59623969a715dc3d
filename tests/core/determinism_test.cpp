// Same spec and seed: bit-identical; 1 against 2 threads: equal to round-off.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "chute/engine/simulation.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"

using namespace chute;

namespace {

Spec small_spec() {
  return parse_spec(R"({"seed": 3, "geometry": {"W": 4, "Lx": 8, "N": 600},
                        "material": {"kn": 2e4}, "numerics": {"dt_over_tc": 0.05}})");
}

Simulation make(const Spec& spec, int threads, bool wide_lanes = true) {
  ChuteScene scene = build_chute(spec);
  EngineParams ep = engine_params(spec, scene.box);
  ep.threads = threads;
  ep.wide_lanes = wide_lanes;
  return Simulation(std::move(scene.particles), ep);
}

template <class V>
bool same_bytes(const V& a, const V& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

template <class V>
double max_diff(const V& a, const V& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

}  // namespace

TEST(Determinism, TwoRunsWithOneSeedAreBitIdentical) {
  for (int threads : {1, 2}) {
    Simulation a = make(small_spec(), threads);
    Simulation b = make(small_spec(), threads);
    a.run(3000);
    b.run(3000);
    ASSERT_GT(a.contacts(), 0u);
    const Particles& p = a.particles();
    const Particles& q = b.particles();
    EXPECT_TRUE(same_bytes(p.x, q.x) && same_bytes(p.y, q.y) && same_bytes(p.z, q.z));
    EXPECT_TRUE(same_bytes(p.vx, q.vx) && same_bytes(p.vy, q.vy) && same_bytes(p.vz, q.vz));
    EXPECT_TRUE(same_bytes(p.wx, q.wx) && same_bytes(p.wy, q.wy) && same_bytes(p.wz, q.wz));
    EXPECT_TRUE(same_bytes(a.neighbours().xi_x, b.neighbours().xi_x));
    EXPECT_EQ(a.neighbours().builds, b.neighbours().builds);
  }
}

TEST(Determinism, OneAndTwoThreadsAgreeToRoundOff) {
  Simulation a = make(small_spec(), 1);
  Simulation b = make(small_spec(), 2);
  a.run(1500);
  b.run(1500);
  ASSERT_GT(a.contacts(), 0u);
  const Particles& p = a.particles();
  const Particles& q = b.particles();
  EXPECT_LT(max_diff(p.x, q.x) + max_diff(p.y, q.y) + max_diff(p.z, q.z), 1e-8);
  EXPECT_LT(max_diff(p.vx, q.vx) + max_diff(p.vy, q.vy) + max_diff(p.vz, q.vz), 1e-6);
}

// run(n) on several threads keeps its team of threads for all n steps and meets at its own
// barrier; n calls of step() open a team for each step. Both give the same bits, through
// neighbour rebuilds.
TEST(Determinism, StepsRunInOneTeamAreBitIdenticalToStepsOneByOne) {
  Simulation a = make(small_spec(), 2);
  Simulation b = make(small_spec(), 2);
  const auto builds = a.neighbours().builds;
  a.run(1500);
  for (int s = 0; s < 1500; ++s) b.step();
  ASSERT_GT(a.neighbours().builds, builds + 2) << "the window must include rebuilds";
  EXPECT_EQ(a.neighbours().builds, b.neighbours().builds);
  EXPECT_EQ(a.step_count(), b.step_count());
  EXPECT_EQ(a.time(), b.time());
  EXPECT_EQ(a.contacts(), b.contacts());
  const Particles& p = a.particles();
  const Particles& q = b.particles();
  EXPECT_TRUE(same_bytes(p.x, q.x) && same_bytes(p.y, q.y) && same_bytes(p.z, q.z));
  EXPECT_TRUE(same_bytes(p.vx, q.vx) && same_bytes(p.vy, q.vy) && same_bytes(p.vz, q.vz));
  EXPECT_TRUE(same_bytes(p.wx, q.wx) && same_bytes(p.wy, q.wy) && same_bytes(p.wz, q.wz));
  EXPECT_TRUE(same_bytes(p.fx, q.fx) && same_bytes(p.tz, q.tz));
  EXPECT_TRUE(same_bytes(a.neighbours().xi_x, b.neighbours().xi_x));
  EXPECT_TRUE(same_bytes(a.wall_history().lo_x, b.wall_history().lo_x));
}

// The contact law four contacts at a time (AVX2, where the CPU has it) and two at a time
// (SSE2) give the same bits, so results do not depend on which one a machine runs.
TEST(Determinism, FourLaneAndTwoLaneContactLawsAreBitIdentical) {
  for (int threads : {1, 2}) {
    Simulation a = make(small_spec(), threads, true);
    Simulation b = make(small_spec(), threads, false);
    a.run(15000);  // until the grains have landed on the base
    b.run(15000);
    ASSERT_GT(a.contacts(), 150u);
    const Particles& p = a.particles();
    const Particles& q = b.particles();
    EXPECT_TRUE(same_bytes(p.x, q.x) && same_bytes(p.y, q.y) && same_bytes(p.z, q.z)) << threads;
    EXPECT_TRUE(same_bytes(p.vx, q.vx) && same_bytes(p.wx, q.wx) && same_bytes(p.fx, q.fx) && same_bytes(p.tz, q.tz))
        << threads;
    EXPECT_TRUE(same_bytes(a.neighbours().xi_x, b.neighbours().xi_x) &&
                same_bytes(a.neighbours().xi_z, b.neighbours().xi_z)) << threads;
  }
}

TEST(Determinism, DifferentSeedsGiveDifferentScenes) {
  Spec s1 = small_spec(), s2 = small_spec();
  s2.seed = 4;
  EXPECT_FALSE(same_bytes(build_chute(s1).particles.vx, build_chute(s2).particles.vx));
}
