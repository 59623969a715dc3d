// The contact law as pure functions (chute/contact/law.hpp, the one the pair loop and the
// sidewalls run): damping, Coulomb cap, tangent-plane spring.
#include <gtest/gtest.h>

#include <cmath>

#include "chute/contact/law.hpp"
#include "chute/engine/material.hpp"
#include "chute/engine/rng.hpp"

using namespace chute;

TEST(ContactLaw, DampingRatioOfThePaperRestitution) {
  // DESIGN.md: e_n = 0.88 gives zeta = 0.04066
  EXPECT_NEAR(damping_ratio(0.88), 0.04066, 5e-6);
  EXPECT_EQ(damping_ratio(1.0), 0.0);
}

TEST(ContactLaw, ContactDurationOfTheTwoSmallestGrains) {
  // t_c = 6.72e-4 for two grains of diameter 0.8 at k_n = 5.6e6
  const double m = grain_mass(0.4);
  EXPECT_NEAR(contact_duration(5.6e6, 0.5 * m, 0.88), 6.72e-4, 0.01e-4);
}

TEST(ContactLaw, NormalForceIsSpringMinusDashpot) {
  EXPECT_DOUBLE_EQ(contact::normal_force(100.0, 2.0, 0.01, -0.5), 100.0 * 0.01 + 2.0 * 0.5);
  EXPECT_DOUBLE_EQ(contact::normal_force(100.0, 2.0, 0.01, 0.5), 100.0 * 0.01 - 2.0 * 0.5);
}

TEST(ContactLaw, TangentialForceNeverExceedsCoulombBound) {
  Rng rng(3);
  for (int trial = 0; trial < 20000; ++trial) {
    Vec3 n{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    n *= 1.0 / norm(n);
    Vec3 xi{rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)};
    const Vec3 vt{rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5)};
    const double fn = rng.uniform(0, 50);
    const double mu = rng.uniform(0, 1);
    const double kt = 1e4;
    const Vec3 ft = contact::tangential_force(xi, n, vt, kt, mu, fn, 1e-3);
    ASSERT_LE(norm(ft), mu * fn * (1 + 1e-12) + 1e-300);
    // the force is the spring's: F_t = -k_t xi, also after truncation
    ASSERT_NEAR(ft.x, -kt * xi.x, 1e-9 * (1 + std::fabs(ft.x)));
  }
}

TEST(ContactLaw, SpringIsTurnedIntoTheTangentPlaneKeepingItsLength) {
  Vec3 xi{0.01, 0.0, 0.002};  // has a component along the new normal
  const Vec3 n{0.0, 0.0, 1.0};
  const double before = norm(xi);
  contact::tangential_force(xi, n, Vec3{}, 1.0, 1e9, 1.0, 1e-3);
  EXPECT_NEAR(dot(xi, n), 0.0, 1e-18);
  EXPECT_NEAR(norm(xi), before, 1e-15);
}

TEST(ContactLaw, SlipVelocityOfRollingContactIsZero) {
  // grain i rolling on a fixed plane below it (n = +z from the plane to i)
  const double r = 0.5, v = 2.0;
  const Vec3 n{0, 0, 1};
  const Vec3 w{0, v / r, 0};  // rolling in +x: w_y = v/R
  const Vec3 vt = contact::slip_velocity(Vec3{v, 0, 0}, n, r * w);
  EXPECT_NEAR(norm(vt), 0.0, 1e-15);
}
