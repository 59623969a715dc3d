// The steady-state test on made-up diagnostic series, with no engine: two windows of a
// quantity agree within steady_tol (or the quantity's floor), a mean is compared over the
// window's points and a running count by its change across the window, and the transient
// ends steady, jammed or not steady as the protocol says.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "chute/run/run_observers.hpp"

using namespace chute;
using namespace chute::steady;

namespace {

// n points 0.5 apart: kinetic energy ke(k), outflow out(k), 4 contacts per grain
template <class Ke, class Out>
std::vector<SeriesPoint> series_of(std::size_t n, Ke ke, Out out) {
  std::vector<SeriesPoint> s;
  for (std::size_t k = 0; k < n; ++k) s.push_back({0.5 * k, ke(k), out(k), 4.0});
  return s;
}

ProtocolSpec protocol() {
  ProtocolSpec pr;
  pr.steady_tol = 0.05;
  pr.jam_ke = 1e-5;
  pr.t_transient_max = 100.0;
  return pr;
}

const std::vector<Quantity> kProtocol = protocol_quantities();

}  // namespace

TEST(SteadyTest, ToleranceIsRelativeToTheLargerMagnitudeWithAnAbsoluteFloor) {
  EXPECT_TRUE(within_tolerance(1.0, 1.04, 0.05, 0.0));
  EXPECT_FALSE(within_tolerance(1.0, 1.06, 0.05, 0.0));
  EXPECT_TRUE(within_tolerance(-1.0, -1.04, 0.05, 0.0));  // magnitudes, not signs
  EXPECT_FALSE(within_tolerance(0.0, 1.0, 0.05, 0.0));
  EXPECT_TRUE(within_tolerance(0.0, 1.5, 0.05, 2.0));     // below the resolution
  EXPECT_FALSE(within_tolerance(0.0, 2.5, 0.05, 2.0));
}

TEST(SteadyTest, AMeanIsTakenOverEachWindowsPointsAndACountByItsChangeAcrossTheWindow) {
  // ke: 1 up to point 4, then 3; outflow grows by 1 a point up to point 4, then by 2
  const std::size_t w = 4;
  const auto s = series_of(2 * w + 1, [&](std::size_t k) { return k <= w ? 1.0 : 3.0; },
                           [&](std::size_t k) { return k <= w ? double(k) : w + 2.0 * (k - w); });
  const Comparison ke = compare_windows(s, kProtocol[0], w, 0.05);
  EXPECT_STREQ(ke.name, "ke_per_grain");
  EXPECT_DOUBLE_EQ(ke.first, 1.0);   // mean of points 1..4
  EXPECT_DOUBLE_EQ(ke.second, 3.0);  // mean of points 5..8
  EXPECT_FALSE(ke.within);
  const Comparison out = compare_windows(s, kProtocol[1], w, 0.05);
  EXPECT_STREQ(out.name, "outflow_mass");
  EXPECT_DOUBLE_EQ(out.first, 4.0);   // point 4 minus point 0
  EXPECT_DOUBLE_EQ(out.second, 8.0);  // point 8 minus point 4
  EXPECT_FALSE(out.within);
}

TEST(SteadyTest, AChangeWindowNeedsOnePointBeforeIt) {
  const auto flat = [](std::size_t) { return 1.0; };
  EXPECT_FALSE(has_two_windows(series_of(8, flat, flat), 4));
  EXPECT_TRUE(has_two_windows(series_of(9, flat, flat), 4));
  EXPECT_FALSE(has_two_windows(series_of(9, flat, flat), 0));
}

TEST(SteadyTest, AFlowWithSteadyEnergyAndOutflowRateIsSteady) {
  const std::size_t w = 10;
  const auto s = series_of(3 * w, [](std::size_t k) { return 0.2 + 0.001 * std::sin(double(k)); },
                           [](std::size_t k) { return 30.0 * k; });
  EXPECT_EQ(verdict(s, kProtocol, w, 2 * w, 0.5 * 2 * w, protocol(), 1e-3), Status::steady);
}

TEST(SteadyTest, AFlowStillAcceleratingIsNotYetSteady) {
  const std::size_t w = 10;
  // the outflow rate grows by 1% a point: 10% between the windows
  const auto s = series_of(3 * w, [](std::size_t) { return 0.2; },
                           [](std::size_t k) { return 30.0 * k * (1.0 + 0.005 * k); });
  EXPECT_EQ(verdict(s, kProtocol, w, 2 * w, 10.0, protocol(), 1e-3), Status::running);
  // the same series once the transient's budget is spent
  EXPECT_EQ(verdict(s, kProtocol, w, 2 * w, 100.0, protocol(), 1e-3), Status::not_steady);
}

TEST(SteadyTest, AnOutflowChangeOfLessThanTwoGrainsCountsAsNone) {
  const std::size_t w = 10;
  // a barely moving pile: one grain crosses in the earlier window, two in the later
  const auto s = series_of(2 * w + 1, [](std::size_t) { return 0.01; },
                           [&](std::size_t k) { return k < 5 ? 0.0 : k < 15 ? 1.0 : 3.0; });
  EXPECT_EQ(verdict(s, kProtocol, w, 2 * w, 10.0, protocol(), 1e-3), Status::steady);
}

TEST(SteadyTest, BothWindowsMustLieInsideTheTransient) {
  const std::size_t w = 10;
  const auto s = series_of(3 * w, [](std::size_t) { return 0.2; }, [](std::size_t k) { return 30.0 * k; });
  EXPECT_EQ(verdict(s, kProtocol, w, 2 * w - 1, 9.5, protocol(), 1e-3), Status::running);
}

TEST(SteadyTest, APileBelowTheJammingEnergyIsJammedWhateverTheWindowsSay) {
  const std::size_t w = 10;
  const auto s = series_of(3 * w, [](std::size_t) { return 1e-6; }, [](std::size_t) { return 0.0; });
  EXPECT_EQ(verdict(s, kProtocol, w, 1, 0.5, protocol(), 1e-3), Status::jammed);
}

TEST(SteadyTest, EveryWatchedQuantityMustAgree) {
  const std::size_t w = 10;
  // energy and outflow steady, but the contacts per grain fall by a third
  auto s = series_of(3 * w, [](std::size_t) { return 0.2; }, [](std::size_t k) { return 30.0 * k; });
  for (std::size_t k = 2 * w; k < s.size(); ++k) s[k].contacts_per_grain = 2.7;
  ASSERT_EQ(verdict(s, kProtocol, w, 2 * w, 10.0, protocol(), 1e-3), Status::steady);
  std::vector<Quantity> watched = kProtocol;
  watched.push_back({"contacts_per_grain", &SeriesPoint::contacts_per_grain, Measure::mean, 0.0});
  EXPECT_EQ(verdict(s, watched, w, 2 * w, 10.0, protocol(), 1e-3), Status::running);
}

// ---- the bed -------------------------------------------------------------------------

namespace {

// a flow steady in energy and outflow (0.2 mgd, 30 grain masses a point) over a bed whose
// z0 and creeping-zone nu are given point by point
template <class Z0, class Nu>
std::vector<SeriesPoint> bed_series(std::size_t n, Z0 z0, Nu nu) {
  auto s = series_of(n, [](std::size_t) { return 0.2; }, [](std::size_t k) { return 30.0 * k; });
  for (std::size_t k = 0; k < n; ++k) {
    s[k].z0 = z0(k);
    s[k].nu_creep = nu(k);
  }
  return s;
}

ProtocolSpec bed_protocol() {
  ProtocolSpec pr = protocol();
  pr.bed_z0_tol = 0.25;
  pr.bed_nu_tol = 0.005;
  return pr;
}

std::vector<Quantity> with_bed() {
  std::vector<Quantity> q = protocol_quantities();
  for (const Quantity& b : bed_quantities(bed_protocol())) q.push_back(b);
  return q;
}

}  // namespace

TEST(SteadyTest, BedToleranceIsAbsoluteNotTheProtocolsRelativeOne) {
  const std::vector<Quantity> bed = bed_quantities(bed_protocol());
  ASSERT_EQ(bed.size(), 2u);
  EXPECT_STREQ(bed[0].name, "z0");
  EXPECT_STREQ(bed[1].name, "nu_creep");
  const std::size_t w = 10;
  // z0 from 20 to 20.3 d between the windows: 1.5%, inside a 5% steady_tol but beyond 0.25 d
  const auto s = bed_series(2 * w, [&](std::size_t k) { return k < w ? 20.0 : 20.3; }, [](std::size_t) { return 0.59; });
  const Comparison z0 = compare_windows(s, bed[0], w, 0.05);
  EXPECT_DOUBLE_EQ(z0.first, 20.0);
  EXPECT_DOUBLE_EQ(z0.second, 20.3);
  EXPECT_FALSE(z0.within);
  // nu 0.590 -> 0.594: inside 0.005
  const auto t = bed_series(2 * w, [](std::size_t) { return 20.0; }, [&](std::size_t k) { return k < w ? 0.590 : 0.594; });
  EXPECT_TRUE(compare_windows(t, bed[1], w, 0.05).within);
  const auto u = bed_series(2 * w, [](std::size_t) { return 20.0; }, [&](std::size_t k) { return k < w ? 0.590 : 0.596; });
  EXPECT_FALSE(compare_windows(u, bed[1], w, 0.05).within);
}

TEST(SteadyTest, ACompactingBedUnderASteadyFlowIsNotYetSteady) {
  const std::size_t w = 10;
  // energy and outflow steady; the bed settles: z0 sinks 0.05 d a point (0.5 d between the
  // windows' means) and nu creeps up 0.001 a point (0.01)
  const auto s = bed_series(3 * w, [](std::size_t k) { return 20.0 - 0.05 * k; },
                            [](std::size_t k) { return 0.57 + 0.001 * k; });
  ASSERT_EQ(verdict(s, kProtocol, w, 2 * w, 10.0, protocol(), 1e-3), Status::steady);  // blind to the bed
  EXPECT_EQ(verdict(s, with_bed(), w, 2 * w, 10.0, bed_protocol(), 1e-3), Status::running);
  EXPECT_EQ(verdict(s, with_bed(), w, 2 * w, 100.0, bed_protocol(), 1e-3), Status::not_steady);
  // the last drift is the last point
  EXPECT_DOUBLE_EQ(last_drift(s, bed_quantities(bed_protocol()), w, 0.0, 100.0, 0.05), s.back().t);
}

TEST(SteadyTest, AnAgedBedWithItsNoiseIsSteady) {
  const std::size_t w = 10;
  // z0 fluctuates by 0.2 d and nu by 0.004 point to point, about a constant
  const auto s = bed_series(3 * w, [](std::size_t k) { return 18.0 + 0.2 * std::sin(1.7 * double(k)); },
                            [](std::size_t k) { return 0.585 + 0.004 * std::cos(2.3 * double(k)); });
  EXPECT_EQ(verdict(s, with_bed(), w, 2 * w, 10.0, bed_protocol(), 1e-3), Status::steady);
  EXPECT_TRUE(std::isnan(last_drift(s, bed_quantities(bed_protocol()), w, 0.0, 100.0, 0.05)));
}

TEST(SteadyTest, TheLastBedDriftIsTheLastPointWhoseWindowsDisagree) {
  const std::size_t w = 4;
  // z0 falls 1 d a point up to point 11 (t = 5.5), then stays at 9: the windows ending at
  // point k (points k-7..k-4 against k-3..k) disagree by more than 0.25 d up to k = 16
  const auto s = bed_series(40, [](std::size_t k) { return k <= 11 ? 20.0 - double(k) : 9.0; },
                            [](std::size_t) { return 0.59; });
  const auto bed = bed_quantities(bed_protocol());
  // at 17: 10..13 has the mean 9.25, 0.25 d from 9: agree; at 16: 9..12 has 9.75
  EXPECT_DOUBLE_EQ(last_drift(s, bed, w, 0.0, 100.0, 0.05), 0.5 * 16);
  // asked only up to t = 5 (point 10): the drift then is at point 10
  EXPECT_DOUBLE_EQ(last_drift(s, bed, w, 0.0, 5.0, 0.05), 5.0);
  // from t = 9 (point 18) on it never drifted
  EXPECT_TRUE(std::isnan(last_drift(s, bed, w, 9.0, 100.0, 0.05)));
}

TEST(SteadyTest, ABedQuantityUnmeasuredInAWindowIsNotCompared) {
  const std::size_t w = 10;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto bed = bed_quantities(bed_protocol());
  // a bed too shallow for a creeping band: nu never measured, z0 flat
  const auto shallow = bed_series(3 * w, [](std::size_t) { return 6.0; }, [&](std::size_t) { return nan; });
  const Comparison c = compare_windows(shallow, bed[1], w, 0.05);
  EXPECT_FALSE(c.measured);
  EXPECT_TRUE(c.within);
  EXPECT_EQ(verdict(shallow, with_bed(), w, 2 * w, 10.0, bed_protocol(), 1e-3), Status::steady);
  // the band appears in the later window only: nothing to compare yet
  const auto appears = bed_series(2 * w, [](std::size_t) { return 7.0; }, [&](std::size_t k) { return k < w ? nan : 0.59; });
  EXPECT_FALSE(compare_windows(appears, bed[1], w, 0.05).measured);
  // a window with some unmeasured points: the mean of the others
  const auto gaps = bed_series(2 * w, [](std::size_t) { return 18.0; },
                               [&](std::size_t k) { return k % 3 == 0 ? nan : k < w ? 0.58 : 0.59; });
  const Comparison g = compare_windows(gaps, bed[1], w, 0.05);
  EXPECT_TRUE(g.measured);
  EXPECT_DOUBLE_EQ(g.first, 0.58);
  EXPECT_DOUBLE_EQ(g.second, 0.59);
  EXPECT_FALSE(g.within);  // 0.01 apart, beyond 0.005
}
