#include "chute/scene/chute.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chute/material.hpp"
#include "chute/rng.hpp"

namespace chute {

Vec3 gravity_for(double theta_deg) {
  const double t = theta_deg * kPi / 180.0;
  return {std::sin(t), 0.0, -std::cos(t)};
}

ChuteScene build_chute(const Spec& spec) {
  const auto& g = spec.geometry;
  const double p = g.polydispersity;
  const double hw = 0.5 * g.W;
  Rng rng(spec.seed);
  ChuteScene scene;
  scene.box = Box{true, g.Lx, true, hw};
  Particles& parts = scene.particles;
  auto draw_radius = [&] { return 0.5 * rng.uniform(1.0 - p, 1.0 + p); };

  // bumpy base: a jittered triangular lattice of spacing d in x whose rows span the
  // whole gap (row spacing at most sqrt(3)/2 d), each grain touching z = 0; no hole,
  // not even beside a sidewall, lets the smallest grain through
  {
    const int nx = base_columns(g);
    const int ny = base_rows(g);
    const double sx = g.Lx / nx;
    const double row = ny > 1 ? (g.W - 1.0) / (ny - 1) : 0.0;
    const double jitter = 0.15;
    for (int r = 0; r < ny; ++r) {
      const double y0 = ny > 1 ? -hw + 0.5 + r * row : 0.0;
      for (int c = 0; c < nx; ++c) {
        const double rad = draw_radius();
        double x = (c + 0.5 * (r % 2)) * sx + rng.uniform(-jitter, jitter);
        x = std::fmod(x + g.Lx, g.Lx);
        double y = y0 + rng.uniform(-jitter, jitter);
        y = std::clamp(y, -hw + rad, hw - rad);
        parts.add(x, y, rad, rad, true);
      }
    }
  }

  // mobile grains: hexagonal layers, spacing 5% above the largest diameter
  const std::int64_t n_mobile = grain_count(spec);
  const double s = 1.05 * (1.0 + p);
  const int nx = std::max(1, static_cast<int>(std::floor(g.Lx / s)));
  const double sx = g.Lx / nx;
  const double sy = s * std::sqrt(3.0) / 2.0;
  const double y_lo = -hw + 0.5 * s, y_hi = hw - 0.5 * s;
  const double y_span = std::max(0.0, y_hi - y_lo);
  const bool offset_fits = y_span >= sy / 3.0 - 1e-12;
  const double dz = offset_fits ? s * std::sqrt(2.0 / 3.0) : s;
  double z = 1.0 + p + 0.5 * s + 0.05;
  std::int64_t placed = 0;
  for (int layer = 0; placed < n_mobile; ++layer, z += dz) {
    const bool b = (layer % 2 == 1);
    const double x_shift = b ? 0.5 * sx : 0.0;
    const double y_shift = (b && offset_fits) ? sy / 3.0 : 0.0;
    const int rows = static_cast<int>(std::floor((y_span - y_shift) / sy + 1e-9)) + 1;
    for (int r = 0; r < rows && placed < n_mobile; ++r) {
      const double y = y_lo + y_shift + r * sy;
      for (int c = 0; c < nx && placed < n_mobile; ++c) {
        const double x = std::fmod(x_shift + (c + 0.5 * (r % 2)) * sx, g.Lx);
        parts.add(x, y, z, draw_radius(), false);
        ++placed;
      }
    }
  }

  // velocities uniform in +-sqrt(2 g R), R = d/2 the mean radius
  const double vmax = std::sqrt(2.0 * 0.5);
  for (std::size_t i = parts.n_frozen; i < parts.n; ++i) {
    parts.vx[i] = rng.uniform(-vmax, vmax);
    parts.vy[i] = rng.uniform(-vmax, vmax);
    parts.vz[i] = rng.uniform(-vmax, vmax);
  }
  scene.rng_state = rng.state();
  return scene;
}

EngineParams engine_params(const Spec& spec, const Box& box) {
  const MaterialSpec& m = spec.material;
  EngineParams ep;
  ep.material = Material{m.kn, m.kt_over_kn, m.en, m.mu_gg, m.mu_gw};
  ep.box = box;
  ep.gravity = gravity_for(spec.protocol.theta_start);
  ep.dt = time_step(spec);
  ep.skin = spec.numerics.skin;
  ep.threads = resolved_threads(spec);
  return ep;
}

}  // namespace chute
