// The Verlet list against brute force, across the periodic boundary and many rebuilds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "chute/engine/rng.hpp"
#include "chute/engine/simulation.hpp"
#include "scenes.hpp"

using namespace chute;

namespace {

using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

PairSet brute_force(const Particles& p, const Box& box, double extra) {
  PairSet s;
  for (std::size_t i = 0; i < p.n; ++i) {
    for (std::size_t j = i + 1; j < p.n; ++j) {
      if (i < p.n_frozen && j < p.n_frozen) continue;
      const double dx = box.wrap_dx(p.x[i] - p.x[j]);
      const double dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      const double cut = p.radius[i] + p.radius[j] + extra;
      if (dx * dx + dy * dy + dz * dz < cut * cut) s.emplace(i, j);
    }
  }
  return s;
}

PairSet listed(const NeighbourList& nl, std::size_t n) {
  PairSet s;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) s.emplace(i, nl.partner[k]);
  }
  return s;
}

// A gas of grains in a short periodic channel between walls, with a few frozen grains.
Simulation gas(int threads) {
  Rng rng(11);
  Particles p;
  for (int k = 0; k < 12; ++k) p.add(rng.uniform(0, 7.0), rng.uniform(-1.4, 1.4), 0.5, 0.5, true);
  for (int k = 0; k < 500; ++k) {
    const double r = rng.uniform(0.4, 0.6);
    p.add(rng.uniform(0, 7.0), rng.uniform(-2.4, 2.4), rng.uniform(1.2, 12.0), r, false);
  }
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    p.vx[i] = rng.uniform(-3, 3) + 2.0;  // a drift through the periodic boundary
    p.vy[i] = rng.uniform(-3, 3);
    p.vz[i] = rng.uniform(-3, 3);
  }
  EngineParams ep = chute::testing::free_space(1e4, 0.9, 0.5, 2e-4, threads);
  ep.box = Box{true, 7.0, true, 3.0};
  ep.gravity = {0, 0, -1};
  ep.skin = 0.15;
  return Simulation(p, ep);
}

}  // namespace

TEST(NeighbourList, MatchesBruteForceAcrossPeriodicBoundaryAfterManyRebuilds) {
  for (int threads : {1, 2}) {
    Simulation sim = gas(threads);
    std::uint64_t last_builds = sim.neighbours().builds;
    int checked_rebuilds = 0;
    for (int s = 0; s < 6000; ++s) {
      sim.step();
      const Particles& p = sim.particles();
      if (sim.neighbours().builds != last_builds) {
        // right after a build the list is exactly the pairs within R_i + R_j + skin
        last_builds = sim.neighbours().builds;
        ASSERT_EQ(listed(sim.neighbours(), p.n), brute_force(p, sim.params().box, sim.params().skin))
            << "step " << s;
        ++checked_rebuilds;
      }
      if (s % 97 == 0) {
        // between builds every touching pair is still listed
        const PairSet list = listed(sim.neighbours(), p.n);
        for (const auto& pr : brute_force(p, sim.params().box, 0.0)) {
          ASSERT_TRUE(list.count(pr)) << "missed contact " << pr.first << "-" << pr.second;
        }
      }
    }
    EXPECT_GT(checked_rebuilds, 20);
    int crossed = 0;
    for (auto c : sim.particles().image_x) crossed += c != 0;
    EXPECT_GT(crossed, 100) << "the test must exercise the periodic boundary";
  }
}

// Grains that drift downstream together, with small motions of their own and no base: the
// list is kept while their displacements since the build stay within half the skin of a
// common shift, however far they have moved, and it still holds every touching pair.
TEST(NeighbourList, AGasThatDriftsAsAWholeKeepsItsListAndEveryContact) {
  for (int threads : {1, 2}) {
    Rng rng(5);
    Particles p;
    for (int ix = 0; ix < 5; ++ix) {  // a loose lattice, 1.4 d apart: 5 x 4 x 8 grains
      for (int iy = 0; iy < 4; ++iy) {
        for (int iz = 0; iz < 8; ++iz) {
          p.add(0.7 + 1.4 * ix, -2.1 + 1.4 * iy, 0.7 + 1.4 * iz, rng.uniform(0.4, 0.6), false);
        }
      }
    }
    for (std::size_t i = 0; i < p.n; ++i) {
      p.vx[i] = 4.0 + rng.uniform(-0.3, 0.3);
      p.vy[i] = rng.uniform(-0.3, 0.3);
      p.vz[i] = rng.uniform(-0.3, 0.3);
    }
    EngineParams ep = chute::testing::free_space(1e4, 0.9, 0.5, 2e-4, threads);
    ep.box = Box{true, 7.0, true, 3.0};
    ep.gravity = {0, 0, 0};
    ep.skin = 0.15;
    Simulation sim(p, ep);
    const std::uint64_t builds_before = sim.neighbours().builds;
    double farthest = 0;  // the largest displacement seen since a build [d]
    for (int s = 0; s < 4000; ++s) {
      sim.step();
      const Particles& q = sim.particles();
      farthest = std::max(farthest, std::sqrt(sim.neighbours().max_displacement2(q, sim.params().box)));
      if (s % 5 == 0) {
        const PairSet list = listed(sim.neighbours(), q.n);
        for (const auto& pr : brute_force(q, sim.params().box, 0.0)) {
          ASSERT_TRUE(list.count(pr)) << "missed contact " << pr.first << "-" << pr.second << " at step " << s;
        }
      }
    }
    // 3.2 d downstream: the usual half-skin test would have rebuilt over 40 times
    const std::uint64_t builds = sim.neighbours().builds - builds_before;
    EXPECT_LE(builds, 12u) << threads << " threads";
    EXPECT_GT(farthest, 4 * 0.5 * ep.skin) << "the list must outlive the usual test";
    EXPECT_LT(farthest, 0.25 * ep.box.lx + 0.01) << "a quarter period is the most a list may see";
  }
}

// Which pairs the list holds beyond the touching ones does not change a grain's bits: a run
// that rebuilds at every step ends in the same state as one that rebuilds when it must.
TEST(NeighbourList, RebuildingAtEveryStepLeavesTheTrajectoryBitForBit) {
  Simulation lazy = gas(1);
  Simulation eager = gas(1);
  for (int s = 0; s < 2500; ++s) {
    lazy.step();
    eager.set_skin(eager.params().skin);  // the list is stale: rebuilt at the next step
    eager.step();
  }
  ASSERT_GT(eager.neighbours().builds, 2 * lazy.neighbours().builds);
  const Particles& a = lazy.particles();
  const Particles& b = eager.particles();
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.vy, b.vy);
  EXPECT_EQ(a.vz, b.vz);
  EXPECT_EQ(a.wx, b.wx);
  EXPECT_EQ(a.wy, b.wy);
  EXPECT_EQ(a.wz, b.wz);
}

TEST(NeighbourList, ContactHistoryIsCarriedAcrossRebuilds) {
  Simulation sim = gas(1);
  sim.run(3000);
  NeighbourList nl = sim.neighbours();
  // remember every spring, force a rebuild, and find each again on its pair
  std::set<std::tuple<std::uint32_t, std::uint32_t, double>> before;
  for (std::size_t i = 0; i < sim.particles().n; ++i)
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k)
      if (nl.xi_x[k] != 0.0) before.emplace(i, nl.partner[k], nl.xi_x[k]);
  ASSERT_GT(before.size(), 10u);
  nl.build(sim.particles(), sim.params().box, sim.params().skin, 1);
  std::set<std::tuple<std::uint32_t, std::uint32_t, double>> after;
  for (std::size_t i = 0; i < sim.particles().n; ++i)
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k)
      if (nl.xi_x[k] != 0.0) after.emplace(i, nl.partner[k], nl.xi_x[k]);
  EXPECT_EQ(before, after);
}

// The grains a partition cannot finish on its own row: exactly those that a row of an
// earlier partition lists (here grains in random index order, so there are many).
TEST(NeighbourList, SharedGrainsAreExactlyThoseListedByAnEarlierPartition) {
  Simulation sim = gas(3);
  sim.run(500);
  const NeighbourList& nl = sim.neighbours();
  const std::size_t n = sim.particles().n;
  ASSERT_EQ(nl.part_begin.size(), 4u);
  auto part_of = [&](std::size_t i) {
    std::size_t t = 0;
    while (i >= nl.part_begin[t + 1]) ++t;
    return t;
  };
  std::vector<std::uint8_t> expect(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      if (part_of(nl.partner[k]) > part_of(i)) expect[nl.partner[k]] = 1;
    }
  }
  EXPECT_EQ(nl.shared, expect);
  std::size_t count = 0;
  for (std::size_t t = 0; t < 3; ++t) {
    for (std::size_t s = nl.shared_begin[t]; s < nl.shared_begin[t + 1]; ++s) {
      const std::uint32_t i = nl.shared_rows[s];
      EXPECT_EQ(part_of(i), t);
      EXPECT_TRUE(expect[i]);
      if (s > nl.shared_begin[t]) {
        EXPECT_LT(nl.shared_rows[s - 1], i);
      }
    }
    count += nl.shared_begin[t + 1] - nl.shared_begin[t];
  }
  EXPECT_EQ(count, static_cast<std::size_t>(std::count(expect.begin(), expect.end(), 1)));
  EXPECT_GT(count, 50u) << "the test must exercise grains shared between partitions";
}

// With many shared grains, 2 and 3 partitions give the one-thread trajectory to round-off.
TEST(NeighbourList, PartitionsSharingManyGrainsAgreeWithOneThread) {
  Simulation one = gas(1);
  one.run(1500);
  for (int threads : {2, 3}) {
    Simulation more = gas(threads);
    more.run(1500);
    ASSERT_GT(more.neighbours().shared_rows.size(), 50u);
    const Particles& p = one.particles();
    const Particles& q = more.particles();
    double dx = 0, dv = 0;
    for (std::size_t i = 0; i < p.n; ++i) {
      dx = std::max({dx, std::fabs(p.x[i] - q.x[i]), std::fabs(p.y[i] - q.y[i]), std::fabs(p.z[i] - q.z[i])});
      dv = std::max({dv, std::fabs(p.vx[i] - q.vx[i]), std::fabs(p.vy[i] - q.vy[i]), std::fabs(p.vz[i] - q.vz[i])});
    }
    EXPECT_LT(dx, 1e-8) << threads << " threads";
    EXPECT_LT(dv, 1e-6) << threads << " threads";
    EXPECT_GT(one.contacts(), 0u);
  }
}

// The step reads and writes the particle arrays four grains at a time: every per-grain
// array starts on a cache line and every partition on a multiple of four grains, so that no
// four-grain group straddles two lines.
TEST(NeighbourList, PartitionsAndGrainArraysStartOnCacheLines) {
  Simulation sim = gas(3);
  sim.run(200);
  const NeighbourList& nl = sim.neighbours();
  ASSERT_EQ(nl.part_begin.size(), 4u);
  for (std::size_t t = 0; t + 1 < nl.part_begin.size(); ++t) {
    EXPECT_EQ(nl.part_begin[t] % 4, 0u) << "partition " << t;
    EXPECT_LT(nl.part_begin[t], nl.part_begin[t + 1]) << "partition " << t << " is empty";
  }
  EXPECT_EQ(nl.part_begin.back(), sim.particles().n);
  auto on_line = [](const void* p) { return reinterpret_cast<std::uintptr_t>(p) % kCacheLine == 0; };
  const Particles& p = sim.particles();
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz, &p.tx,
                        &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia, &nl.ref_x, &nl.ref_y,
                        &nl.ref_z}) {
    EXPECT_TRUE(on_line(a->data()));
  }
  const WallHistory& w = sim.wall_history();
  for (const auto* a : {&w.lo_x, &w.lo_y, &w.lo_z, &w.hi_x, &w.hi_y, &w.hi_z}) EXPECT_TRUE(on_line(a->data()));
}

namespace {

// Grains packed closely enough that many candidates sit on the cut-off, some beyond the
// grid's ends in x (periodic) and a few frozen, with partner ids across the whole range.
Particles crowd(std::uint64_t seed, std::size_t n, double lx) {
  Rng rng(seed);
  Particles p;
  for (int k = 0; k < 20; ++k) p.add(rng.uniform(0, lx), rng.uniform(-2.0, 2.0), 0.5, 0.5, true);
  for (std::size_t k = 0; k < n; ++k) {
    p.add(rng.uniform(0, lx), rng.uniform(-2.4, 2.4), rng.uniform(0.8, 6.0), rng.uniform(0.4, 0.6), false);
  }
  return p;
}

}  // namespace

TEST(NeighbourList, FourLaneAndOneLaneSearchesMakeTheSameList) {
  for (const double lx : {7.0, 4.0, 3.0}) {  // 4 and 3: fewer than three columns, one column holds all
    for (const bool periodic : {true, false}) {
      const Particles p = crowd(periodic ? 5 : 6, 900, lx);
      const Box box{periodic, lx, true, 3.0};
      for (const int parts : {1, 2, 3}) {
        NeighbourList narrow, wide;
        narrow.set_wide_search(false);
        wide.set_wide_search(true);
        narrow.build(p, box, 0.3, parts);
        wide.build(p, box, 0.3, parts);
        SCOPED_TRACE("lx " + std::to_string(lx) + (periodic ? " periodic" : " bounded") + ", partitions " +
                     std::to_string(parts));
        ASSERT_EQ(narrow.offset, wide.offset);
        ASSERT_EQ(narrow.partner, wide.partner);
        ASSERT_EQ(narrow.part_begin, wide.part_begin);
        EXPECT_EQ(listed(wide, p.n), brute_force(p, box, 0.3));
      }
    }
  }
}
