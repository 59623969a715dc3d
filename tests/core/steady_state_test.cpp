// The steady-state test on made-up diagnostic series, with no engine: two windows of a
// quantity agree within steady_tol (or the quantity's floor), a mean is compared over the
// window's points and a running count by its change across the window, and the transient
// ends steady, jammed or not steady as the protocol says.
#include <gtest/gtest.h>

#include <cmath>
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
