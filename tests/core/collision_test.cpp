// Binary collisions: restitution, contact duration, rolling, angular momentum.
#include <gtest/gtest.h>

#include <cmath>

#include "chute/engine/material.hpp"
#include "chute/engine/simulation.hpp"
#include "scenes.hpp"

using namespace chute;
using chute::testing::free_space;

namespace {

constexpr double kKn = 1e5;
constexpr double kEn = 0.88;

struct CollisionOutcome {
  double restitution;
  double duration;
};

// Linear interpolation of the time at which a gap crosses zero between two steps.
double crossing_time(double t0, double gap0, double gap1, double dt) {
  return t0 + dt * gap0 / (gap0 - gap1);
}

// Steps until `gap` has closed and opened again; returns the time in between.
template <class Gap>
double contact_time(Simulation& sim, Gap gap, double dt) {
  double t_in = -1, t_out = -1;
  for (int s = 0; s < 200000 && t_out < 0; ++s) {
    const double g0 = gap(), t0 = sim.time();
    sim.step();
    const double g1 = gap();
    if (g0 > 0 && g1 <= 0) t_in = crossing_time(t0, g0, g1, dt);
    if (g0 <= 0 && g1 > 0) t_out = crossing_time(t0, g0, g1, dt);
  }
  return t_out - t_in;
}

// Two equal grains approach head-on along x at relative speed 1.
CollisionOutcome grain_grain(double radius, double dt_over_tc) {
  const double m_eff = 0.5 * grain_mass(radius);
  const double tc = contact_duration(kKn, m_eff, kEn);
  const double dt = dt_over_tc * tc;
  Particles p;
  p.add(-radius - 0.01, 0, 0, radius, false);
  p.add(radius + 0.01, 0, 0, radius, false);
  p.vx[0] = 0.5;
  p.vx[1] = -0.5;
  Simulation sim(p, free_space(kKn, kEn, 0.5, dt));
  auto gap = [&] { return sim.particles().x[1] - sim.particles().x[0] - 2 * radius; };
  const double duration = contact_time(sim, gap, dt);
  const double v_rel = sim.particles().vx[1] - sim.particles().vx[0];
  return {v_rel / 1.0, duration};
}

// One grain hits the sidewall at y = -W/2 at normal speed 1.
CollisionOutcome grain_wall(double radius, double dt_over_tc) {
  const double m = grain_mass(radius);
  const double tc = contact_duration(kKn, m, kEn);
  const double dt = dt_over_tc * tc;
  Particles p;
  p.add(0, -5.0 + radius + 0.01, 0, radius, false);
  p.vy[0] = -1.0;
  EngineParams ep = free_space(kKn, kEn, 0.5, dt);
  ep.box.walls = true;
  ep.box.half_w = 5.0;
  Simulation sim(p, ep);
  auto gap = [&] { return sim.particles().y[0] + 5.0 - radius; };
  const double duration = contact_time(sim, gap, dt);
  return {sim.particles().vy[0] / 1.0, duration};
}

}  // namespace

class HeadOnCollision : public ::testing::TestWithParam<double> {};

TEST_P(HeadOnCollision, GrainGrainReproducesRestitutionAndContactDuration) {
  const double r = GetParam();
  const CollisionOutcome c = grain_grain(r, 1.0 / 50.0);
  const double tc = contact_duration(kKn, 0.5 * grain_mass(r), kEn);
  EXPECT_NEAR(c.restitution, kEn, 0.005 * kEn);
  EXPECT_NEAR(c.duration, tc, 0.01 * tc);
}

TEST_P(HeadOnCollision, GrainWallReproducesRestitutionAndContactDuration) {
  const double r = GetParam();
  const CollisionOutcome c = grain_wall(r, 1.0 / 50.0);
  const double tc = contact_duration(kKn, grain_mass(r), kEn);
  EXPECT_NEAR(c.restitution, kEn, 0.005 * kEn);
  EXPECT_NEAR(c.duration, tc, 0.01 * tc);
}

TEST_P(HeadOnCollision, RestitutionErrorShrinksWithTheTimeStep) {
  const double r = GetParam();
  const double coarse = std::fabs(grain_grain(r, 0.2).restitution - kEn);
  const double fine = std::fabs(grain_grain(r, 0.01).restitution - kEn);
  EXPECT_LT(fine, coarse);
  const double wall_coarse = std::fabs(grain_wall(r, 0.2).restitution - kEn);
  const double wall_fine = std::fabs(grain_wall(r, 0.01).restitution - kEn);
  EXPECT_LT(wall_fine, wall_coarse);
}

// smallest and largest grains of the paper's +-20% polydispersity
INSTANTIATE_TEST_SUITE_P(SmallestAndLargest, HeadOnCollision, ::testing::Values(0.4, 0.6));

TEST(Rolling, SlidingSphereEndsRollingAtFiveSevenths) {
  // gravity presses the grain on the flat sidewall y = -W/2; it starts sliding along x
  const double r = 0.5, v0 = 1.0, mu = 0.5;
  const double tc = contact_duration(kKn, grain_mass(r), kEn);
  Particles p;
  p.add(0, -5.0 + r - grain_mass(r) / kKn, 0, r, false);  // resting overlap m g / k_n
  p.vx[0] = v0;
  EngineParams ep = free_space(kKn, kEn, mu, tc / 50.0);
  ep.box.walls = true;
  ep.box.half_w = 5.0;
  ep.gravity = {0, -1, 0};
  Simulation sim(p, ep);
  // while sliding, friction decelerates at mu g
  const double t_slide = 0.2;
  sim.run(static_cast<std::uint64_t>(t_slide / ep.dt));
  EXPECT_NEAR(sim.particles().vx[0], v0 - mu * sim.time(), 0.01 * v0);
  // the slip ends at t = 2 v0 / (7 mu g); run well past it, then average over many
  // periods of the undamped (gamma_t = 0) elastic oscillation of the tangential spring
  sim.run(static_cast<std::uint64_t>(1.0 / ep.dt));
  double v_mean = 0, wr_mean = 0;
  const int n_avg = static_cast<int>(0.5 / ep.dt);
  for (int s = 0; s < n_avg; ++s) {
    sim.step();
    v_mean += sim.particles().vx[0] / n_avg;
    wr_mean += sim.particles().wz[0] * r / n_avg;
  }
  EXPECT_NEAR(v_mean, 5.0 / 7.0 * v0, 0.005 * v0);
  // rolling without slip on a wall below in y: contact point velocity v_x + R w_z = 0
  EXPECT_NEAR(wr_mean, -v_mean, 0.005 * v0);
  EXPECT_NEAR(sim.particles().wx[0], 0.0, 1e-9);
}

TEST(ObliqueCollision, ConservesLinearAndAngularMomentum) {
  const double tc = contact_duration(kKn, 0.5 * grain_mass(0.4), kEn);
  Particles p;
  p.add(-0.6, 0.25, 0.1, 0.45, false);
  p.add(0.6, -0.2, -0.05, 0.55, false);
  p.vx[0] = 1.0; p.vy[0] = 0.3; p.wz[0] = 4.0; p.wx[0] = -2.0;
  p.vx[1] = -0.8; p.vz[1] = 0.2; p.wy[1] = 3.0;
  Simulation sim(p, free_space(kKn, kEn, 0.5, tc / 50.0));
  double before[6], after[6];
  for (int a = 0; a < 3; ++a) {
    before[a] = chute::testing::total_momentum(sim.particles(), a);
    before[3 + a] = chute::testing::total_angular_momentum(sim.particles(), a);
  }
  bool touched = false;
  for (int s = 0; s < 4000; ++s) {
    sim.step();
    touched = touched || sim.contacts() > 0;
  }
  ASSERT_EQ(sim.contacts(), 0u) << "the grains must have separated";
  ASSERT_TRUE(touched);
  // the collision changed the spins (friction acted) ...
  EXPECT_GT(std::fabs(sim.particles().wz[0] - 4.0), 1e-3);
  // ... but not the totals: the lever arms reach the contact point, so the torques
  // balance the moment of the pair force exactly (with lever arms R_i the error
  // would be delta n x F_t, about 1e-4 here)
  for (int a = 0; a < 3; ++a) {
    after[a] = chute::testing::total_momentum(sim.particles(), a);
    after[3 + a] = chute::testing::total_angular_momentum(sim.particles(), a);
  }
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(after[k], before[k], 2e-13) << "component " << k;
}
