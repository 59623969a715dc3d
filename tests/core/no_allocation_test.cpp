// The step loop allocates nothing once running (counts every operator new).
#include <gtest/gtest.h>

#include "chute/run/run.hpp"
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
