// A sample allocates nothing once the sampler has begun (counts every operator new).
#include <gtest/gtest.h>

#include "core/allocation_counter.hpp"
#include "chute/measure/profiles.hpp"


TEST(MeasureNoAllocation, SamplingDoesNotAllocate) {
  using namespace chute;
  Particles p;
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 8; ++i) p.add(0.6 + 1.1 * i + 0.05 * k, -1.6 + 1.05 * j, 0.6 + 0.95 * k, 0.4 + 0.02 * ((i + j + k) % 6), false);
  EngineParams e;
  e.box = Box{true, 8.8, true, 2.2};
  e.dt = 1e-3;
  Simulation sim(std::move(p), e);
  measure::SamplerConfig c;
  c.W = 4.4;
  c.Lx = 8.8;
  c.dz = 0.1;
  c.dy = 0.1;
  c.expected_samples = 50;
  measure::ProfileSampler sampler(c);
  sampler.begin(sim);
  EngineState st = sim.export_state();
  const long before = g_allocations.load();
  for (int s = 0; s < 50; ++s) {
    st.particles.z[s % st.particles.n] += 0.01;
    sim.restore(st);  // into the arrays the engine holds: no allocation
    sampler.sample(sim);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(sampler.samples(), 50);
}
