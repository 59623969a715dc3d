// The step loop allocates nothing once running (counts every operator new).
#include <gtest/gtest.h>

#include <cmath>

#include "chute/run/run.hpp"
#include "chute/run/run_observers.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"
#include "core/allocation_counter.hpp"


TEST(NoAllocation, StepLoopDoesNotAllocateAfterWarmUp) {
  for (int threads : {1, 2}) {
    const chute::Spec spec = chute::parse_spec(
        R"({"geometry": {"W": 4, "Lx": 8, "N": 400}, "material": {"kn": 2e4},
            "protocol": {"t_start": 2, "theta": 30, "t_transient_max": 2, "t_sample": 2, "steady_window": 1},
            "numerics": {"threads": )" + std::to_string(threads) + "}}");
    chute::Run run(spec);
    chute::Simulation& sim = const_cast<chute::Simulation&>(run.simulation());
    sim.run(2000);  // warm-up: the neighbour list reaches its working size
    const auto builds = sim.neighbours().builds;
    const long before = g_allocations.load();
    sim.run(3000);
    const long during = g_allocations.load() - before;
    EXPECT_GT(sim.neighbours().builds, builds) << "the window must include rebuilds";
    EXPECT_EQ(during, 0) << "allocations in 3000 steps with " << threads << " thread(s)";
  }
}

// The counter must see the cache-line allocations of the grain arrays too, or the test
// above would miss them.
TEST(NoAllocation, CounterSeesCacheLineAllocations) {
  const long before = g_allocations.load();
  chute::GrainVector<double> v(100);
  v.resize(1000);
  EXPECT_GE(g_allocations.load() - before, 2);
}

// The diagnostic series with the bed watched records its points, bed included, without
// allocating: the slabs and the points are reserved when it is built.
TEST(NoAllocation, TheBedWatchRecordsWithoutAllocating) {
  const chute::Spec spec = chute::parse_spec(
      R"({"geometry": {"W": 4, "Lx": 8, "N": 400}, "material": {"kn": 2e4},
          "protocol": {"t_start": 2, "theta": 30, "t_transient_max": 2, "t_sample": 2, "steady_window": 1},
          "numerics": {"threads": 1}})");
  ASSERT_TRUE(spec.protocol.watch_bed);
  chute::ChuteScene scene = chute::build_chute(spec);
  chute::Simulation sim(std::move(scene.particles), chute::engine_params(spec, scene.box));
  chute::DiagnosticSeries series(chute::time_step(spec), 100.0, chute::measure::BedProbe::for_spec(spec));
  series.record(sim);  // warm-up
  const long before = g_allocations.load();
  for (int k = 0; k < 50; ++k) series.record(sim);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(series.points().back().z0));
}
