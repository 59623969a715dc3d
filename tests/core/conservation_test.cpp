// A dense elastic, frictionless gas in free space: momentum and energy.
#include <gtest/gtest.h>

#include <cmath>

#include "chute/engine/material.hpp"
#include "chute/engine/rng.hpp"
#include "chute/engine/simulation.hpp"
#include "scenes.hpp"

using namespace chute;

namespace {

constexpr double kKn = 1e4;

// 10 x 10 x 10 grains, polydisperse, on a lattice 2% wider than the largest diameter
Particles dense_gas() {
  Rng rng(5);
  Particles p;
  const double s = 1.2 * 1.02;
  for (int a = 0; a < 10; ++a)
    for (int b = 0; b < 10; ++b)
      for (int c = 0; c < 10; ++c) p.add(a * s, b * s, c * s, 0.5 * rng.uniform(0.8, 1.2), false);
  for (std::size_t i = 0; i < p.n; ++i) {
    p.vx[i] = rng.uniform(-1, 1);
    p.vy[i] = rng.uniform(-1, 1);
    p.vz[i] = rng.uniform(-1, 1);
  }
  return p;
}

double total_energy(const Simulation& sim) {
  const Particles& p = sim.particles();
  double e = sim.kinetic_energy();
  for (std::size_t i = 0; i < p.n; ++i)
    for (std::size_t j = i + 1; j < p.n; ++j) {
      const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      const double delta = p.radius[i] + p.radius[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
      if (delta > 0) e += 0.5 * kKn * delta * delta;
    }
  return e;
}

double smallest_tc() { return contact_duration(kKn, 0.5 * grain_mass(0.4), 1.0); }

struct Drift {
  double energy;         // largest |E - E0| / E0 over the run
  double momentum;       // largest change of a momentum component
  double angular;        // largest change of an angular momentum component
  std::size_t contacts;  // contacts seen in total
};

Drift run_gas(double dt, int steps, int threads = 1) {
  Simulation sim(dense_gas(), chute::testing::free_space(kKn, 1.0, 0.0, dt, threads));
  const double e0 = total_energy(sim);
  double p0[3], l0[3];
  for (int a = 0; a < 3; ++a) {
    p0[a] = chute::testing::total_momentum(sim.particles(), a);
    l0[a] = chute::testing::total_angular_momentum(sim.particles(), a);
  }
  Drift d{0, 0, 0, 0};
  const int every = steps / 20;
  for (int s = 1; s <= steps; ++s) {
    sim.step();
    d.contacts += sim.contacts();
    if (s % every == 0) {
      d.energy = std::max(d.energy, std::fabs(total_energy(sim) - e0) / e0);
      for (int a = 0; a < 3; ++a) {
        d.momentum = std::max(d.momentum, std::fabs(chute::testing::total_momentum(sim.particles(), a) - p0[a]));
        d.angular = std::max(d.angular, std::fabs(chute::testing::total_angular_momentum(sim.particles(), a) - l0[a]));
      }
    }
  }
  return d;
}

}  // namespace

TEST(ElasticGas, ConservesMomentumAndAngularMomentumToRoundOff) {
  for (int threads : {1, 2}) {
    const Drift d = run_gas(smallest_tc() / 50.0, 4000, threads);
    EXPECT_GT(d.contacts, 10000u) << "the gas must collide";
    EXPECT_LT(d.momentum, 1e-11);
    EXPECT_LT(d.angular, 1e-10);
  }
}

// Velocity Verlet across the kink of a linear contact at onset: the energy error of
// a head-on collision falls as dt^3 (see HeadOnElasticCollisionEnergyErrorFallsFast),
// but that of an oblique one only as dt (also found with an independent two-body
// integrator), and the gas is dominated by oblique contacts. So the gas test asserts
// a small error that converges, at least like dt.
TEST(ElasticGas, EnergyErrorIsSmallAndConvergesWithTheTimeStep) {
  const double dt = smallest_tc() / 50.0;
  const Drift coarse = run_gas(dt, 10000);
  const Drift fine = run_gas(0.5 * dt, 20000);
  EXPECT_GT(coarse.contacts, 10000u);
  EXPECT_LT(coarse.energy, 1e-3);
  const double ratio = coarse.energy / fine.energy;
  EXPECT_GT(ratio, 1.5) << "coarse " << coarse.energy << " fine " << fine.energy;
}

namespace {

// rms relative energy error of head-on (offset 0) or oblique elastic collisions over random phases
double collision_energy_error(double dt_over_tc, double offset) {
  const double tc = contact_duration(kKn, 0.5 * grain_mass(0.5), 1.0);
  const double dt = dt_over_tc * tc;
  Rng rng(1);
  double sum2 = 0;
  const int trials = 100;
  for (int t = 0; t < trials; ++t) {
    Particles p;
    const double gap = rng.uniform() * dt * 0.5 + 1e-9;
    p.add(-0.5 - gap, 0, 0, 0.5, false);
    p.add(0.5 + gap, offset, 0, 0.5, false);
    p.vx[0] = 0.5;
    p.vx[1] = -0.5;
    Simulation sim(p, chute::testing::free_space(kKn, 1.0, 0.0, dt));
    const double e0 = sim.kinetic_energy();
    sim.run(static_cast<std::uint64_t>(3 * tc / dt) + 100);
    const double e = (sim.kinetic_energy() - e0) / e0;
    sum2 += e * e;
  }
  return std::sqrt(sum2 / trials);
}

}  // namespace

TEST(ElasticCollision, HeadOnEnergyErrorFallsAtLeastFourfoldWhenDtHalves) {
  const double coarse = collision_energy_error(1.0 / 50, 0.0);
  const double fine = collision_energy_error(1.0 / 100, 0.0);
  EXPECT_LT(coarse, 1e-3);
  EXPECT_GT(coarse / fine, 4.0) << coarse << " " << fine;
}

TEST(ElasticCollision, ObliqueEnergyErrorConvergesAtFirstOrder) {
  const double coarse = collision_energy_error(1.0 / 50, 0.3);
  const double fine = collision_energy_error(1.0 / 100, 0.3);
  EXPECT_LT(coarse, 1e-3);
  EXPECT_GT(coarse / fine, 1.7) << coarse << " " << fine;
}
