// The paper's fits on synthetic profiles with noise (analysis/fits.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chute/analysis/fits.hpp"

namespace {

using namespace chute::analysis;

// The synthetic flow: nu = nu0/2 [1 + tanh(2 (z0 - z)/l)];
// v = A [1 + tanh((z - zi)/w)] above z_j = z0 - l, continued below as a pure exponential
// with the same value and slope (so lambda = w / (1 - tanh((z_j - zi)/w)));
// transverse v(y, z) = v(z) [1 - (1 - rho) (cosh(y/D) - 1)/(cosh(W/2D) - 1)].
struct Truth {
  double nu0 = 0.6, z0 = 25, l = 4;
  double A = 2, zi = 25, w = 3;
  double rho = 0.6, D = 2;
  double zj() const { return z0 - l; }
  double lambda() const { return w / (1.0 - std::tanh((zj() - zi) / w)); }
  double gammadot() const { return A / w; }
  double h() const { return (z0 - zi) + w + 0.5 * l; }  // tangent meets v = 0 at zi - w
  double nu(double z) const { return 0.5 * nu0 * (1 + std::tanh(2 * (z0 - z) / l)); }
  double v(double z) const {
    if (z >= zj()) return A * (1 + std::tanh((z - zi) / w));
    return A * (1 + std::tanh((zj() - zi) / w)) * std::exp((z - zj()) / lambda());
  }
  double shape(double y, double W) const { return (std::cosh(y / D) - 1) / (std::cosh(0.5 * W / D) - 1); }
};

struct Synthetic {
  FlowProfile total;
  std::vector<FlowProfile> blocks;
  SidewallProfile side;
  std::vector<SidewallProfile> side_blocks;
};

// nblocks profiles with independent noise, and their mean as the whole period; with
// nblocks = 0 the whole period is the noise-free profile and there are no blocks.
Synthetic make(const Truth& t, double W, double noise_nu, double noise_v, std::uint64_t seed, int nblocks = 10) {
  const double dz = 0.25, dy = 0.5;
  const int nz = 160, ny = static_cast<int>(std::lround(W / dy));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  Synthetic s;
  std::vector<double> z(nz), y(ny);
  for (int k = 0; k < nz; ++k) z[k] = (k + 0.5) * dz;
  for (int j = 0; j < ny; ++j) y[j] = -0.5 * W + (j + 0.5) * dy;
  auto empty_flow = [&] {
    FlowProfile f;
    f.z = z;
    f.nu.assign(nz, 0);
    f.vx.assign(nz, 0);
    f.wy.assign(nz, 0);
    f.Nc.assign(nz, 0);
    f.mass.assign(nz, 0);
    return f;
  };
  auto empty_side = [&] {
    SidewallProfile p;
    p.y = y;
    p.z = z;
    p.mass.assign(nz * ny, 0);
    p.vx.assign(nz * ny, 0);
    return p;
  };
  s.total = empty_flow();
  s.side = empty_side();
  const int periods = std::max(nblocks, 1);
  for (int b = 0; b < periods; ++b) {
    FlowProfile f = empty_flow();
    SidewallProfile p = empty_side();
    for (int k = 0; k < nz; ++k) {
      f.nu[k] = t.nu(z[k]) + noise_nu * g(rng);
      f.vx[k] = t.v(z[k]) * (1 + noise_v * g(rng));
      f.mass[k] = t.nu(z[k]);
      f.wy[k] = 0.5 * t.gammadot();
      f.Nc[k] = 4.0;
      for (int j = 0; j < ny; ++j) {
        p.mass[k * ny + j] = t.nu(z[k]);
        p.vx[k * ny + j] = t.v(z[k]) * (1 - (1 - t.rho) * t.shape(y[j], W)) * (1 + noise_v * g(rng));
      }
    }
    for (int k = 0; k < nz; ++k) {
      s.total.nu[k] += f.nu[k] / periods;
      s.total.vx[k] += f.vx[k] / periods;
      s.total.mass[k] += f.mass[k] / periods;
      s.total.wy[k] += f.wy[k] / periods;
      s.total.Nc[k] += f.Nc[k] / periods;
      for (int j = 0; j < ny; ++j) {
        s.side.mass[k * ny + j] += p.mass[k * ny + j] / periods;
        s.side.vx[k * ny + j] += p.vx[k * ny + j] / periods;
      }
    }
    if (nblocks == 0) continue;
    s.blocks.push_back(std::move(f));
    s.side_blocks.push_back(std::move(p));
  }
  return s;
}

// |estimate - truth| within 4 reported standard errors, and the error itself small
void expect_recovered(const Scalar& s, double truth, double max_sigma, const char* name) {
  ASSERT_TRUE(s.ok()) << name << ": " << s.reason;
  ASSERT_TRUE(std::isfinite(s.uncertainty)) << name << ": " << s.uncertainty_reason;
  EXPECT_GT(s.uncertainty, 0.0) << name;
  EXPECT_LT(s.uncertainty, max_sigma) << name;
  EXPECT_NEAR(s.value, truth, 4 * s.uncertainty) << name << " (uncertainty " << s.uncertainty << ")";
  EXPECT_EQ(s.blocks, 10) << name;
}

TEST(Fits, SyntheticProfilesWithNoiseRecoverTheirParametersWithinUncertainty) {
  const Truth t;
  const double W = 10;
  const Synthetic s = make(t, W, 0.01, 0.01, 42);
  const FlowScalars f = analyse_flow(s.total, s.blocks, s.side, s.side_blocks, W);
  expect_recovered(f.nu0, t.nu0, 0.005, "nu0");
  expect_recovered(f.z0, t.z0, 0.05, "z0");
  expect_recovered(f.l, t.l, 0.1, "l");
  expect_recovered(f.gammadot, t.gammadot(), 0.02, "gammadot");
  expect_recovered(f.v_inflection, t.A, 0.15, "v_inflection");
  expect_recovered(f.depth_inflection, t.z0 - t.zi, 0.2, "depth_inflection");
  expect_recovered(f.h, t.h(), 0.3, "h");
  expect_recovered(f.lambda, t.lambda(), 0.05, "lambda");
  expect_recovered(f.kappa, t.gammadot() / std::sqrt(W), 0.01, "kappa");
  // the band between depths -l/2 and l/2: mass-weighted mean of v over those slabs
  double m = 0, mv = 0;
  for (std::size_t k = 0; k < s.total.z.size(); ++k) {
    const double z = s.total.z[k];
    if (z >= t.z0 - 0.5 * t.l && z <= t.z0 + 0.5 * t.l) {
      m += t.nu(z);
      mv += t.nu(z) * t.v(z);
    }
  }
  expect_recovered(f.v_centre, mv / m, 0.05, "v_centre");
  expect_recovered(f.v_s, t.rho * mv / m, 0.05, "v_s");
  expect_recovered(f.Delta_vx, t.D, 0.2, "Delta_vx");
  EXPECT_NEAR(f.Nc_creep.value, 4.0, 1e-12);
  EXPECT_NEAR(f.wy_over_half_gammadot.value, 1.0, 0.05);
  EXPECT_EQ(f.regime, "I");  // l/W = 0.4
}

// Contacts with a kink: ln Nc = ln Nk + b (nu - nu_k), b = b_below under the kink, b_above over it.
struct Contacts {
  double nu_k = 0.54, Nk = 0.06, b_below = 10, b_above = 60, wall = 0.3, interior = 0.62 / 0.6;
  double Nc(double nu) const { return Nk * std::exp((nu < nu_k ? b_below : b_above) * (nu - nu_k)); }
};

TEST(Fits, PaperEstimatorsOnSyntheticProfilesRecoverTheirKnownValuesWithinUncertainty) {
  const Truth t;
  const Contacts c;
  const double W = 10;
  Synthetic s = make(t, W, 0.002, 0.01, 7);
  // contact numbers (1% noise), sidewall contacts, the interior cells' nu and the flux
  std::mt19937_64 rng(8);
  std::normal_distribution<double> g(0, 1);
  auto fill = [&](FlowProfile& f, double noise) {
    const std::size_t n = f.z.size();
    f.Nc.assign(n, 0);
    f.Nc_wall.assign(n, c.wall);
    f.nu_interior.assign(n, 0);
    f.phi.assign(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      f.Nc[k] = c.Nc(t.nu(f.z[k])) * (1 + noise * g(rng));
      f.nu_interior[k] = c.interior * f.nu[k];
      f.phi[k] = f.nu[k] * f.vx[k];
    }
  };
  fill(s.total, 0.003);
  for (auto& b : s.blocks) fill(b, 0.01);
  const FlowScalars f = analyse_flow(s.total, s.blocks, s.side, s.side_blocks, W);

  expect_recovered(f.V_at_minus_half_l, t.v(t.z0 + 0.5 * t.l), 0.05, "V_at_minus_half_l");
  expect_recovered(f.nu0_interior, c.interior * t.nu0, 0.005, "nu0_interior");
  expect_recovered(f.nu_kink, c.nu_k, 0.01, "nu_kink");
  expect_recovered(f.Nc_kink, c.Nk, 0.01, "Nc_kink");
  // the plateau: the mass-weighted mean below depth 2 l (nu within 0.1% of nu0 there)
  double m = 0, mn = 0;
  for (double z = 0.5 * 0.25; z < 40; z += 0.25) {
    if (z >= 3.0 && z <= t.z0 - 2 * t.l) {
      m += t.nu(z);
      mn += t.nu(z) * c.Nc(t.nu(z));
    }
  }
  const double plateau = mn / m;
  expect_recovered(f.Nc_plateau, plateau, 0.01, "Nc_plateau");
  expect_recovered(f.Nc_plateau_with_walls, plateau + c.wall, 0.01, "Nc_plateau_with_walls");
  // half height: nu where Nc = plateau/2 (above the kink), then the depth of that nu
  const double nu_half = c.nu_k + std::log(0.5 * plateau / c.Nk) / c.b_above;
  const double depth_half = 0.5 * t.l * std::atanh(2 * nu_half / t.nu0 - 1);
  expect_recovered(f.depth_Nc_half, depth_half, 0.05, "depth_Nc_half");
  EXPECT_GT(f.depth_Nc_half.value, 0.5 * t.l) << "N_c rises deeper than nu";
  // flux outside depths [-l/2, l/2], by quadrature of nu v
  double all = 0, inside = 0;
  for (double z = 0; z < 40; z += 0.001) {
    const double phi = t.nu(z + 0.0005) * t.v(z + 0.0005) * 0.001;
    all += phi;
    if (std::fabs(z + 0.0005 - t.z0) <= 0.5 * t.l) inside += phi;
  }
  ASSERT_TRUE(f.flux_outside_flowing_zone.ok()) << f.flux_outside_flowing_zone.reason;
  EXPECT_NEAR(f.flux_outside_flowing_zone.value, 1 - inside / all,
              4 * f.flux_outside_flowing_zone.uncertainty + 0.005);
  expect_recovered(f.lambda_equal_weights, t.lambda(), 0.05, "lambda_equal_weights");
  ASSERT_TRUE(f.v_s_over_V_max.ok()) << f.v_s_over_V_max.reason;
  EXPECT_NEAR(f.v_s_over_V_max.value, f.v_s.value / f.V_max.value, 1e-12);
  EXPECT_TRUE(std::isfinite(f.v_s_over_V_max.uncertainty));
}

TEST(Fits, KinkOfTwoLinesIsFoundBetweenThePoints) {
  std::vector<double> x, y;
  for (int i = 0; i < 30; ++i) {
    x.push_back(0.3 + 0.01 * i);
    y.push_back(x.back() < 0.47 ? -3 + 2 * (x.back() - 0.47) : -3 + 40 * (x.back() - 0.47));
  }
  const KinkFit k = fit_kink(x, y);
  ASSERT_TRUE(k.ok) << k.reason;
  EXPECT_NEAR(k.x_kink, 0.47, 1e-3);
  EXPECT_NEAR(k.y_kink, -3, 1e-3);
  EXPECT_NEAR(k.slope_below, 2, 1e-2);
  EXPECT_NEAR(k.slope_above, 40, 1e-1);
  EXPECT_FALSE(fit_kink({0.1, 0.2, 0.3}, {1, 2, 3}).ok);
}

TEST(Fits, DeltaVxThatTheBlocksDoNotPinDownIsNullWithTheReason) {
  // W = 5 with a sidewall length far beyond W/2 and noisy blocks: the cosh shape is almost a
  // parabola, each block's Delta_vx lands anywhere
  Truth t;
  t.D = 6;
  const double W = 5;
  const Synthetic s = make(t, W, 0.002, 0.03, 11);
  const FlowScalars f = analyse_flow(s.total, s.blocks, s.side, s.side_blocks, W);
  ASSERT_TRUE(f.v_s.ok()) << f.v_s.reason;
  EXPECT_FALSE(f.Delta_vx.ok());
  EXPECT_TRUE(f.Delta_vx.reason.find("ill-conditioned") != std::string::npos ||
              f.Delta_vx.reason.find("parabola") != std::string::npos)
      << f.Delta_vx.reason;
  // a well-resolved wall layer stays a measurement
  const Truth sharp;
  const Synthetic r = make(sharp, 10, 0.002, 0.01, 12);
  const FlowScalars g = analyse_flow(r.total, r.blocks, r.side, r.side_blocks, 10);
  ASSERT_TRUE(g.Delta_vx.ok()) << g.Delta_vx.reason;
  EXPECT_LE(g.Delta_vx.uncertainty, 0.5 * g.Delta_vx.value);
}

TEST(Fits, SavitzkyGolayKeepsACubicAndSmoothsNoise) {
  std::vector<double> cubic, noisy;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 0.01);
  for (int i = 0; i < 100; ++i) {
    const double x = 0.1 * i;
    cubic.push_back(0.2 + 0.1 * x - 0.03 * x * x + 0.002 * x * x * x);
    noisy.push_back(0.5 + g(rng));
  }
  const std::vector<double> s = savitzky_golay(cubic, 41, 3);
  for (int i = 0; i < 100; ++i) EXPECT_NEAR(s[i], cubic[i], 1e-9) << i << " (edges included)";
  const std::vector<double> n = savitzky_golay(noisy, 41, 3);
  double var_in = 0, var_out = 0;
  for (int i = 20; i < 80; ++i) {
    var_in += (noisy[i] - 0.5) * (noisy[i] - 0.5);
    var_out += (n[i] - 0.5) * (n[i] - 0.5);
  }
  EXPECT_LT(var_out, 0.15 * var_in) << "a 41-point cubic keeps about a tenth of white noise";
}

TEST(Fits, WallLayerOfTheVolumeFractionIsWhereItHasRisenNinetyPercent) {
  // 0.1 d bins across W = 20: nu = nu_c - (nu_c - nu_w) (1 - x/L)^3 within L = 5 d of each wall
  // (x the distance from it), then flat; the rise is 90% done near x = L (1 - 0.1^(1/3)). On top,
  // the wall layering: an oscillation of period 0.9 d decaying over 1 d, which the smoothing
  // (window 4 d, degree 3) has to remove.
  const double W = 20, L = 5, nu_c = 0.6, nu_w = 0.45;
  std::vector<double> y, nu, layered;
  for (int j = 0; j < 200; ++j) {
    y.push_back(-0.5 * W + 0.05 + 0.1 * j);
    const double x = 0.5 * W - std::fabs(y.back());
    const double rise = x < L ? std::pow(1 - x / L, 3) : 0.0;
    nu.push_back(nu_c - (nu_c - nu_w) * rise);
    layered.push_back(nu.back() + 0.05 * std::cos(2 * M_PI * x / 0.9) * std::exp(-x));
  }
  // the rise is measured from the wall-most cell, at x = 0.05
  const double truth = L - (L - 0.05) * std::cbrt(0.1);
  const WallLayer smooth = fit_wall_layer(y, nu, W);
  ASSERT_TRUE(smooth.ok) << smooth.reason;
  EXPECT_NEAR(smooth.delta, truth, 0.02);
  EXPECT_NEAR(smooth.nu_centre, nu_c, 1e-6);
  const WallLayer wl = fit_wall_layer(y, layered, W);
  ASSERT_TRUE(wl.ok) << wl.reason;
  EXPECT_NEAR(wl.delta, truth, 0.25);
  // no depletion at the walls: no layer to report
  EXPECT_FALSE(fit_wall_layer(y, std::vector<double>(200, 0.6), W).ok);
}

TEST(Fits, VmaxIsTheTopOfTheDenseFlow) {
  // v increases up to the dilute cut (nu = 0.05 nu0), so V_max is v there
  Truth t;
  const double W = 10;
  const Synthetic s = make(t, W, 0.0, 0.0, 1, 0);
  const FlowScalars f = analyse_flow(s.total, {}, s.side, {}, W);
  double vtop = 0;
  for (std::size_t k = 0; k < s.total.z.size(); ++k)
    if (t.nu(s.total.z[k]) >= 0.05 * t.nu0) vtop = t.v(s.total.z[k]);
  ASSERT_TRUE(f.V_max.ok()) << f.V_max.reason;
  EXPECT_NEAR(f.V_max.value, vtop, 0.01 * vtop);
  EXPECT_NEAR(f.V_max_scaled.value, f.V_max.value / (std::sqrt(W) * f.l.value), 1e-12);
  EXPECT_FALSE(std::isfinite(f.V_max.uncertainty));
  EXPECT_EQ(f.V_max.uncertainty_reason, "no blocks");
}

TEST(Fits, RegimeFollowsFlowingLengthOverGap) {
  Truth t;
  t.l = 6;
  for (double W : {4.0, 8.0}) {
    const Synthetic s = make(t, W, 0.002, 0.002, 3, 4);
    const FlowScalars f = analyse_flow(s.total, s.blocks, s.side, s.side_blocks, W);
    ASSERT_TRUE(f.l_over_W.ok());
    EXPECT_EQ(f.regime, t.l / W >= 1 ? "II" : "I") << "W = " << W;
  }
}

TEST(Fits, ParabolicTransverseProfileGivesSlidingVelocityButNoDeltaVx) {
  const double W = 5;
  std::vector<double> y, v, w;
  for (int j = 0; j < 10; ++j) {
    y.push_back(-2.25 + 0.5 * j);
    const double eta = 2 * y.back() / W;
    v.push_back(3.0 - 1.2 * eta * eta);
    w.push_back(1.0);
  }
  const CoshFit f = fit_sidewall(y, v, w, W);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.v_c, 3.0, 1e-9);
  EXPECT_NEAR(f.v_s, 1.8, 1e-9);
  EXPECT_FALSE(std::isfinite(f.delta));
  EXPECT_FALSE(f.delta_reason.empty());
}

// A cosh wall layer (Delta_vx = 0.2 d) sampled by cells of 1 d cannot give the slip velocity
// at the wall: the fit says so; cells of 0.25 d resolve it.
TEST(Fits, SlipVelocityIsNotExtrapolatedThroughAWallLayerThinnerThanTheCells) {
  const double W = 5, delta = 0.2, vc = 3.0, vs = 1.0;
  auto profile = [&](double dy, std::vector<double>& y, std::vector<double>& v, std::vector<double>& w) {
    const int cells = static_cast<int>(std::lround(W / dy));
    for (int j = 0; j < cells; ++j) {
      y.push_back(-0.5 * W + (j + 0.5) * dy);
      v.push_back(vc - (vc - vs) * (std::cosh(y.back() / delta) - 1) / (std::cosh(0.5 * W / delta) - 1));
      w.push_back(1.0);
    }
  };
  std::vector<double> y, v, w;
  profile(1.0, y, v, w);
  const CoshFit coarse = fit_sidewall(y, v, w, W);
  ASSERT_TRUE(coarse.ok) << coarse.reason;
  EXPECT_NEAR(coarse.v_c, vc, 1e-3);
  EXPECT_FALSE(std::isfinite(coarse.v_s));
  EXPECT_NE(coarse.v_s_reason.find("thinner than the cells"), std::string::npos) << coarse.v_s_reason;
  y.clear(); v.clear(); w.clear();
  profile(0.25, y, v, w);
  const CoshFit fine = fit_sidewall(y, v, w, W);
  ASSERT_TRUE(fine.ok) << fine.reason;
  EXPECT_NEAR(fine.v_s, vs, 1e-4);
  EXPECT_NEAR(fine.delta, delta, 1e-4);
  EXPECT_TRUE(fine.v_s_reason.empty());
}

TEST(Fits, FitsWithoutDataSayWhyInsteadOfGuessing) {
  // no grains at all
  FlowProfile empty;
  for (int k = 0; k < 50; ++k) {
    empty.z.push_back(k + 0.5);
    empty.nu.push_back(0);
    empty.vx.push_back(NAN);
    empty.mass.push_back(0);
  }
  FlowScalars f = analyse_flow(empty, {}, {}, {}, 5);
  EXPECT_FALSE(f.nu0.ok());
  EXPECT_FALSE(f.nu0.reason.empty());
  EXPECT_FALSE(f.h.ok());
  EXPECT_FALSE(f.h.reason.empty());
  EXPECT_TRUE(f.regime.empty());
  EXPECT_FALSE(f.regime_reason.empty());
  // a pile that fills the whole grid has no free surface to fit
  FlowProfile full = empty;
  for (auto& v : full.nu) v = 0.6;
  f = analyse_flow(full, {}, {}, {}, 5);
  EXPECT_FALSE(f.nu0.ok());
  EXPECT_NE(f.nu0.reason.find("free surface"), std::string::npos) << f.nu0.reason;
  // a bed at rest: no shear rate, so no h
  Truth t;
  Synthetic s = make(t, 5, 0, 0, 2, 0);
  for (auto& v : s.total.vx) v = 0;
  f = analyse_flow(s.total, {}, s.side, {}, 5);
  EXPECT_TRUE(f.nu0.ok());
  EXPECT_FALSE(f.gammadot.ok());
  EXPECT_FALSE(f.h.ok());
  EXPECT_FALSE(f.lambda.ok());
}

TEST(Fits, BlockStandardErrorIsTheSpreadOverRootBlocks) {
  EXPECT_NEAR(block_standard_error({1, 2, 3, 4}), std::sqrt(5.0 / 12.0), 1e-15);
  EXPECT_NEAR(block_standard_error({1, NAN, 3}), 1.0, 1e-15);
  EXPECT_TRUE(std::isnan(block_standard_error({2.0})));
}

TEST(Fits, CreepFitRecoversDecayLength) {
  std::vector<double> z, v;
  std::vector<int> slabs;
  for (int k = 0; k < 30; ++k) {
    z.push_back(0.5 * k);
    v.push_back(0.3 * std::exp((z.back() - 10.0) / 1.7));
    slabs.push_back(k);
  }
  v[3] = -1e-9;  // unresolved slabs are dropped
  const CreepFit f = fit_creep(z, v, {}, slabs);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.lambda, 1.7, 1e-12);
  EXPECT_EQ(f.slabs.size(), 29u);
}

}  // namespace

// T_xx = c gamma-dot^chi on an exponential velocity profile (the creeping zone's shape): the
// slope of ln T_xx against ln gamma-dot gives chi back, within its reported error with noise;
// slabs outside the band, and where gamma-dot or T_xx is not positive, are left out.
TEST(Fits, TemperatureExponentRecoversChiFromTheProfiles) {
  std::vector<double> z, vx, txx;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (double zz = -20; zz <= 10; zz += 1) {
    z.push_back(zz);
    vx.push_back(3.0 * std::exp(zz / 2.5));  // gamma-dot = vx / 2.5
    const double g = vx.back() / 2.5;
    txx.push_back(0.7 * std::pow(g, 1.5) * std::exp(noise(rng)));
  }
  const chute::analysis::Scalar chi = chute::analysis::fit_temperature_exponent(z, vx, txx, -17, 0);
  ASSERT_TRUE(chi.ok()) << chi.reason;
  EXPECT_NEAR(chi.value, 1.5, 3 * chi.uncertainty);
  EXPECT_GT(chi.uncertainty, 0.0);
  EXPECT_LT(chi.uncertainty, 0.05);
  // the band matters: above z = 0 the temperature follows another law, which is not fitted
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (z[k] > 0.5) txx[k] = 1e3;
  }
  EXPECT_NEAR(chute::analysis::fit_temperature_exponent(z, vx, txx, -17, 0).value, chi.value, 1e-12);
  // negative strain rates and empty temperatures are skipped; too few slabs say why
  std::vector<double> flat(z.size(), 1.0);
  const chute::analysis::Scalar none = chute::analysis::fit_temperature_exponent(z, flat, txx, -17, 0);
  EXPECT_FALSE(none.ok());
  EXPECT_FALSE(none.reason.empty());
}
