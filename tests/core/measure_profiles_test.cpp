// The profile sampler on hand-placed configurations (measure/profiles.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "chute/measure/bed.hpp"
#include "chute/measure/profiles.hpp"

namespace {

using namespace chute;
using namespace chute::measure;
constexpr double kPi = 3.14159265358979323846;

EngineParams box_params(double W, double Lx) {
  EngineParams p;
  p.material = Material{1e4, 2.0 / 7.0, 0.88, 0.5, 0.5};
  p.box = Box{true, Lx, true, 0.5 * W};
  p.gravity = {0, 0, 0};
  p.dt = 1e-3;
  p.skin = 0.2;
  p.threads = 1;
  return p;
}

SamplerConfig grid(double W, double Lx, double dz, double dy, double z_hi, int blocks, std::int64_t expected) {
  SamplerConfig c;
  c.W = W;
  c.Lx = Lx;
  c.dz = dz;
  c.dy = dy;
  c.blocks = blocks;
  c.expected_samples = expected;
  c.z_lo = 0.0;
  c.z_hi = z_hi;
  return c;
}

// volume of a sphere of radius r centred at zc between z0 and z1, by integrating pi (r^2 - u^2)
double slab_share(double r, double zc, double z0, double z1) {
  const double a = std::clamp(z0 - zc, -r, r), b = std::clamp(z1 - zc, -r, r);
  auto prim = [&](double u) { return kPi * (r * r * u - u * u * u / 3.0); };
  return b > a ? prim(b) - prim(a) : 0.0;
}

// Simple cubic lattice of unit spheres, spacing a, layers centred at (k + 1/2) a.
Particles cubic_lattice(double a, int nx, int ny, int nz, double vx) {
  Particles p;
  const double W = ny * a;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        p.add((i + 0.5) * a, -0.5 * W + (j + 0.5) * a, (k + 0.5) * a, 0.5, false);
        p.vx.back() = vx;
      }
  return p;
}

TEST(MeasureProfiles, LatticeGivesExactVolumeFraction) {
  const double a = 1.25;
  const int nx = 8, ny = 4, nz = 6;
  const double W = ny * a, Lx = nx * a;
  Simulation sim(cubic_lattice(a, nx, ny, nz, 0.3), box_params(W, Lx));
  const double nu_lattice = (kPi / 6.0) / (a * a * a);

  // slabs of one lattice spacing each hold one whole layer
  ProfileSampler coarse(grid(W, Lx, a, a, 10 * a, 1, 3));
  coarse.begin(sim);
  for (int s = 0; s < 3; ++s) coarse.sample(sim);
  const ProfileData d = coarse.profiles();
  ASSERT_EQ(d.samples, 3);
  for (int k = 0; k < 10; ++k) {
    const double expected = k < nz ? nu_lattice : 0.0;
    EXPECT_NEAR(d.nu[k], expected, 1e-14) << "slab " << k;
    if (k < nz) {
      EXPECT_NEAR(d.vx[k], 0.3, 1e-14);
      EXPECT_NEAR(d.phi[k], 0.3 * nu_lattice, 1e-14);
    }
  }
  // and the transverse cells of one spacing hold one column each
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) EXPECT_NEAR(d.t_nu[k * ny + j], nu_lattice, 1e-14);

  // slabs of a/5 resolve the layering: each holds its share of the spheres
  ProfileSampler fine(grid(W, Lx, a / 5, a, 10 * a, 1, 1));
  fine.begin(sim);
  fine.sample(sim);
  const ProfileData f = fine.profiles();
  for (int k = 0; k < 5 * nz; ++k) {
    const double z0 = k * a / 5, z1 = (k + 1) * a / 5;
    double vol = 0;
    for (int layer = 0; layer < nz; ++layer) vol += nx * ny * slab_share(0.5, (layer + 0.5) * a, z0, z1);
    EXPECT_NEAR(f.nu[k], vol / (W * Lx * a / 5), 1e-13) << "fine slab " << k;
  }
  EXPECT_EQ(f.outside_fraction, 0.0);
}

// v_x = gammadot z + s y + noise, v_y, v_z = noise, with grains at random places:
// the temperature must be the noise variance, the gradients removed.
TEST(MeasureProfiles, RigidShearWithThermalNoiseGivesTemperatureEqualToNoiseVariance) {
  const double W = 6, Lx = 10, H = 8;
  const double gammadot = 2.0, s = 0.5;
  const double var[3] = {0.04, 0.01, 0.0225};
  const int n = 2000, samples = 200;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> ux(0, Lx), uy(-0.5 * W + 0.5, 0.5 * W - 0.5), uz(0.5, H - 0.5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Particles p;
  for (int i = 0; i < n; ++i) p.add(ux(rng), uy(rng), uz(rng), 0.5, false);
  Simulation sim(std::move(p), box_params(W, Lx));
  ProfileSampler sampler(grid(W, Lx, 1.0, 1.0, H, 10, samples));
  sampler.begin(sim);
  EngineState st = sim.export_state();
  for (int t = 0; t < samples; ++t) {
    Particles& q = st.particles;
    for (std::size_t i = 0; i < q.n; ++i) {
      q.x[i] = ux(rng);
      q.y[i] = uy(rng);
      q.z[i] = uz(rng);
      q.vx[i] = gammadot * q.z[i] + s * q.y[i] + std::sqrt(var[0]) * gauss(rng);
      q.vy[i] = std::sqrt(var[1]) * gauss(rng);
      q.vz[i] = std::sqrt(var[2]) * gauss(rng);
    }
    sim.restore(st);
    sampler.sample(sim);
  }
  sampler.finish();
  const ProfileData d = sampler.profiles();
  // a bin-mean-only estimate would add gammadot^2 Var(z in slab) ~ 0.5 to T_xx
  for (int k = 1; k < 7; ++k) {
    EXPECT_NEAR(d.Txx[k], var[0], 0.05 * var[0]) << "slab " << k;
    EXPECT_NEAR(d.Tyy[k], var[1], 0.05 * var[1]) << "slab " << k;
    EXPECT_NEAR(d.Tzz[k], var[2], 0.05 * var[2]) << "slab " << k;
    EXPECT_NEAR(d.T[k], (var[0] + var[1] + var[2]) / 3, 0.05 * var[0]) << "slab " << k;
    EXPECT_NEAR(d.vx[k], gammadot * d.z[k], 0.02) << "slab " << k;
    for (int j = 1; j < 5; ++j) {
      EXPECT_NEAR(d.t_T[k * 6 + j], (var[0] + var[1] + var[2]) / 3, 0.1 * var[0]) << k << " " << j;
      EXPECT_NEAR(d.t_Txx[k * 6 + j], var[0], 0.1 * var[0]) << k << " " << j;
      EXPECT_NEAR(d.t_Tyy[k * 6 + j], var[1], 0.1 * var[1]) << k << " " << j;
    }
    // the paper's slab temperature removes the vertical shear but keeps the transverse
    // profile s y of the mean: T_xx gains s^2 Var(y), y uniform over a width W - 1
    const double transverse = s * s * (W - 1) * (W - 1) / 12.0;
    EXPECT_NEAR(d.Txx_slab[k], var[0] + transverse, 0.05 * (var[0] + transverse)) << "slab " << k;
    EXPECT_NEAR(d.Tyy_slab[k], var[1], 0.05 * var[1]) << "slab " << k;
    EXPECT_NEAR(d.Tzz_slab[k], var[2], 0.05 * var[2]) << "slab " << k;
    EXPECT_NEAR(d.T_slab[k], (d.Txx_slab[k] + d.Tyy_slab[k] + d.Tzz_slab[k]) / 3, 1e-12) << "slab " << k;
  }
}

// Grains on a lattice move one lattice spacing per sample: one crossing per row per sample.
TEST(MeasureProfiles, GrainsCrossingThePeriodicBoundaryGiveTheirOutflowRate) {
  const double Lx = 10, W = 4, v = 0.5;
  const int nx = 5, rows = 3, layers = 2;
  const double sx = Lx / nx, dt = sx / v;
  Particles p;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < rows; ++j)
      for (int i = 0; i < nx; ++i) {
        p.add((i + 0.5) * sx, -1.2 + 1.2 * j, 0.6 + 1.2 * k, 0.5, false);
        p.vx.back() = v;
      }
  Simulation sim(std::move(p), box_params(W, Lx));
  const int samples = 40;
  ProfileSampler sampler(grid(W, Lx, 0.5, 1.0, 4.0, 10, samples));
  sampler.begin(sim);
  EngineState st = sim.export_state();
  for (int t = 1; t <= samples; ++t) {
    Particles& q = st.particles;
    for (std::size_t i = 0; i < q.n; ++i) {
      q.x[i] += sx;
      if (q.x[i] >= Lx) {
        q.x[i] -= Lx;
        ++q.image_x[i];
      }
    }
    st.step = static_cast<std::uint64_t>(t);
    st.time = t * dt;
    sim.restore(st);
    sampler.sample(sim);
  }
  // Q = dm / (dT W rho_p) with one unit mass per row and layer every dt
  const double q_expected = rows * layers / (dt * W * kGrainDensity);
  const ProfileData d = sampler.profiles();
  EXPECT_NEAR(d.q_star, q_expected, 1e-12);
  EXPECT_NEAR(d.duration, samples * dt, 1e-12);
  // the flux integral: all grains move at v, so int nu v_x dz = N m v / (rho_p W Lx)
  EXPECT_NEAR(d.q_star_integral, q_expected, 1e-12);
  for (int b = 0; b < sampler.blocks(); ++b) EXPECT_NEAR(sampler.profiles(b).q_star, q_expected, 1e-12) << b;
}

TEST(MeasureProfiles, ContactNumberCountsTouchingGrainsBaseGrainsAndWalls) {
  // columns at y = -1.2, 0, 1.2; the outer ones press into walls at +-1.6995
  const double Lx = 6, W = 3.399;
  Particles p;
  const double ys[3] = {-1.2, 0.0, 1.2};
  for (double y : ys)
    for (int i = 0; i < 5; ++i) p.add(0.6 + 1.2 * i, y, 0.5, 0.5, true);  // base, not touching each other
  for (int layer = 1; layer <= 2; ++layer)
    for (double y : ys)
      for (int i = 0; i < 5; ++i) p.add(0.6 + 1.2 * i, y, 0.5 + 0.999 * layer, 0.5, false);
  Simulation sim(std::move(p), box_params(W, Lx));
  // one slab holding everything: layer-1 grains touch two grains, layer-2 grains one
  ProfileSampler sampler(grid(W, Lx, 10.0, W, 10.0, 1, 1));
  sampler.begin(sim);
  sampler.sample(sim);
  const ProfileData d = sampler.profiles();
  EXPECT_NEAR(d.Nc[0], 1.5, 1e-12);
  EXPECT_NEAR(d.Nc_wall[0], 2.0 / 3.0, 1e-12);
}

TEST(MeasureProfiles, BlocksSplitTheSamplingPeriodEvenly) {
  Simulation sim(cubic_lattice(1.25, 4, 2, 2, 0.1), box_params(2.5, 5));
  ProfileSampler sampler(grid(2.5, 5, 1.0, 1.25, 5, 4, 8));
  sampler.begin(sim);
  EngineState st = sim.export_state();
  for (int s = 0; s < 10; ++s) {
    st.step = static_cast<std::uint64_t>(s + 1);
    st.time = 0.5 * (s + 1);
    sim.restore(st);
    sampler.sample(sim);
  }
  EXPECT_EQ(sampler.samples(), 10);
  EXPECT_EQ(sampler.profiles(0).samples, 2);
  EXPECT_EQ(sampler.profiles(1).samples, 2);
  EXPECT_EQ(sampler.profiles(2).samples, 2);
  EXPECT_EQ(sampler.profiles(3).samples, 4) << "samples beyond the plan join the last block";
  EXPECT_NEAR(sampler.profiles(1).duration, 1.0, 1e-12);
  EXPECT_NEAR(sampler.profiles().duration, 5.0, 1e-12);
  sampler.finish();
  EXPECT_THROW(sampler.sample(sim), std::logic_error);
}

// Copying the named arrays and counters into a fresh sampler and continuing gives
// bit-identical accumulators.
TEST(MeasureProfiles, SamplerRestoredFromItsStateContinuesBitIdentically) {
  const double W = 4, Lx = 6;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Particles p;
  for (int i = 0; i < 120; ++i) p.add(Lx * (0.5 + 0.5 * u(rng)), 1.4 * u(rng), 3 + 2.5 * u(rng), 0.45 + 0.1 * std::fabs(u(rng)), false);
  Simulation sim(std::move(p), box_params(W, Lx));
  auto shake = [&](int t) {
    EngineState st = sim.export_state();
    Particles& q = st.particles;
    for (std::size_t i = 0; i < q.n; ++i) {
      q.vx[i] = u(rng);
      q.vy[i] = u(rng);
      q.vz[i] = u(rng);
      q.wz[i] = u(rng);
      q.z[i] += 0.01 * u(rng);
    }
    st.step = static_cast<std::uint64_t>(t);
    st.time = 0.1 * t;
    sim.restore(st);
  };
  SamplerConfig cfg = grid(W, Lx, 0.3, 0.5, 8, 5, 10);
  ProfileSampler a(cfg);
  a.begin(sim);
  for (int t = 1; t <= 4; ++t) {
    shake(t);
    a.sample(sim);
  }
  ProfileSampler b(cfg);
  {
    std::map<std::string, std::vector<double>*> dst;
    for (auto& n : b.state_arrays()) dst[n.name] = n.data;
    for (auto& n : a.state_arrays()) *dst.at(n.name) = *n.data;
    std::map<std::string, std::int64_t*> cdst;
    for (auto& n : b.state_counters()) cdst[n.name] = n.value;
    for (auto& n : a.state_counters()) *cdst.at(n.name) = *n.value;
  }
  b.restored();
  for (int t = 5; t <= 10; ++t) {
    shake(t);
    a.sample(sim);
    b.sample(sim);
  }
  const auto sa = a.state_arrays(), sb = b.state_arrays();
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    ASSERT_EQ(sa[i].data->size(), sb[i].data->size()) << sa[i].name;
    EXPECT_TRUE(*sa[i].data == *sb[i].data) << sa[i].name << " differs after the restore";
  }
  EXPECT_EQ(a.samples(), b.samples());

  // a damaged array is refused
  ProfileSampler c(cfg);
  for (auto& n : c.state_arrays()) {
    for (auto& m : a.state_arrays())
      if (m.name == n.name) *n.data = *m.data;
  }
  for (auto& n : c.state_counters()) {
    for (auto& m : a.state_counters())
      if (m.name == n.name) *n.value = *m.value;
  }
  c.state_arrays()[1].data->pop_back();
  EXPECT_THROW(c.restored(), std::runtime_error);
}

}  // namespace

// ---- the bed probe -------------------------------------------------------------------

namespace {
const double kSphereInUnitCube = std::acos(-1.0) / 6.0;  // a unit sphere's share of a unit cube
}

// A simple cubic lattice of unit spheres 16 layers high fills every 1-d slab to pi/6: the
// half-maximum crossing lies halfway between the top layer's centre and the empty slab
// above, at the lattice's top z = 16, and the creeping band (slab centres 3.5 .. 7.5, up to
// z0/2 = 8) holds pi/6.
TEST(BedProbe, ALatticeBedHasItsTopAsZ0AndItsPackingAsTheCreepingNu) {
  const Particles p = cubic_lattice(1.0, 6, 4, 16, 0.0);
  chute::measure::BedProbe probe(4.0, 6.0, 40);
  const chute::measure::BedMeasure m = probe.measure(p);
  EXPECT_NEAR(m.z0, 16.0, 1e-12);
  EXPECT_NEAR(m.nu_creep, kSphereInUnitCube, 1e-12);
  for (std::size_t k = 0; k < 16; ++k) EXPECT_NEAR(probe.nu()[k], kSphereInUnitCube, 1e-12) << k;
  EXPECT_EQ(probe.nu()[16], 0.0);
  // measured again: the same numbers (the slabs start from zero each time)
  const chute::measure::BedMeasure again = probe.measure(p);
  EXPECT_EQ(again.z0, m.z0);
  EXPECT_EQ(again.nu_creep, m.nu_creep);
}

// Frozen base grains are not the bed; a pile 6 layers high has no slab centred between 3 d
// and z0/2 = 3, so no creeping nu; grains above the grid's top are left out.
TEST(BedProbe, BaseGrainsAreLeftOutAndAShallowPileHasNoCreepingBand) {
  Particles p;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 6; ++i) p.add(i + 0.5, -2.0 + j + 0.5, 20.5, 0.5, true);  // frozen, high up
  const Particles lattice = cubic_lattice(1.0, 6, 4, 6, 0.0);
  for (std::size_t i = 0; i < lattice.n; ++i) p.add(lattice.x[i], lattice.y[i], lattice.z[i], 0.5, false);
  p.add(1.0, 0.0, 100.0, 0.5, false);  // a grain in the gas above the grid
  chute::measure::BedProbe probe(4.0, 6.0, 30);
  const chute::measure::BedMeasure m = probe.measure(p);
  EXPECT_NEAR(m.z0, 6.0, 1e-12);
  EXPECT_TRUE(std::isnan(m.nu_creep));
  EXPECT_EQ(probe.nu()[20], 0.0);  // the frozen layer is not counted
}
