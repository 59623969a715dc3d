#include "chute/scene/chute.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <tuple>

#include "chute/engine/material.hpp"
#include "chute/engine/rng.hpp"

namespace chute {

Vec3 gravity_for(double theta_deg) {
  const double t = theta_deg * kPi / 180.0;
  return {std::sin(t), 0.0, -std::cos(t)};
}

namespace {

// A 2-D cell grid over the floor, periodic in x, for the grains lying on it.
class FloorGrid {
 public:
  FloorGrid(double Lx, double W, double reach) : Lx_(Lx), hw_(0.5 * W) {
    nx_ = std::max(1, static_cast<int>(std::floor(Lx / reach)));
    ny_ = std::max(1, static_cast<int>(std::floor(W / reach)));
    cells_.resize(static_cast<std::size_t>(nx_) * ny_);
  }
  void add(const std::vector<BaseGrain>& g, int i) { cells_[cell(g[i].x, g[i].y)].push_back(i); }
  // calls f(j, dx, dy) for every grain within one cell of (x, y); dx, dy from grain j to (x, y)
  template <class F>
  void near(const std::vector<BaseGrain>& g, double x, double y, F&& f) const {
    const int cx = cx_of(x), cy = cy_of(y);
    const int sx = std::min(nx_, 3), sy = std::min(ny_, 3);
    for (int ox = 0; ox < sx; ++ox) {
      const int ix = ((cx - 1 + ox) % nx_ + nx_) % nx_;
      for (int oy = 0; oy < sy; ++oy) {
        const int iy = ny_ < 3 ? oy : cy - 1 + oy;
        if (iy < 0 || iy >= ny_) continue;
        for (int j : cells_[static_cast<std::size_t>(ix) * ny_ + iy]) {
          double dx = x - g[j].x;
          dx -= Lx_ * std::round(dx / Lx_);
          f(j, dx, y - g[j].y);
        }
      }
    }
  }

 private:
  int cx_of(double x) const { return std::clamp(static_cast<int>(std::floor(x / Lx_ * nx_)), 0, nx_ - 1); }
  int cy_of(double y) const { return std::clamp(static_cast<int>(std::floor((y + hw_) / (2 * hw_) * ny_)), 0, ny_ - 1); }
  std::size_t cell(double x, double y) const { return static_cast<std::size_t>(cx_of(x)) * ny_ + cy_of(y); }
  double Lx_, hw_;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> cells_;
};

constexpr std::uint64_t kPourStream = 0x706f757265642121ULL;  // the pour's own random stream
constexpr int kMaxMisses = 2000;

}  // namespace

PouredBase pour_base(const GeometrySpec& g, std::uint64_t seed) {
  const double p = g.polydispersity, hw = 0.5 * g.W, Lx = g.Lx;
  const double r_min = 0.5 * (1.0 - p), r_max = 0.5 * (1.0 + p);
  Rng rng(seed ^ kPourStream);
  PouredBase out;
  std::vector<BaseGrain>& b = out.grains;
  FloorGrid grid(Lx, g.W, 2.0 * r_max);
  auto free_at = [&](double x, double y, double r) {  // no overlap with a grain on the floor
    bool ok = true;
    grid.near(b, x, y, [&](int j, double dx, double dy) {
      ok = ok && dx * dx + dy * dy >= 4.0 * r * b[j].r * (1.0 - 1e-12);
    });
    return ok;
  };
  auto place = [&](double x, double y, double r) {
    b.push_back({x, y, r});
    grid.add(b, static_cast<int>(b.size()) - 1);
  };

  // rain
  for (int misses = 0; misses < kMaxMisses;) {
    ++out.drops;
    const double r = 0.5 * rng.uniform(1.0 - p, 1.0 + p);
    const double x = rng.uniform(0.0, Lx);
    const double y = hw > r ? rng.uniform(-hw + r, hw - r) : 0.0;
    // the grain on the floor it meets first (highest contact point), if any
    int hit = -1;
    double top = -1.0;
    grid.near(b, x, y, [&](int j, double dx, double dy) {
      const double h2 = dx * dx + dy * dy, reach = r + b[j].r;
      if (h2 < reach * reach) {
        const double zc = b[j].r + std::sqrt(reach * reach - h2);
        if (zc > top) {
          top = zc;
          hit = j;
        }
      }
    });
    bool placed = false;
    if (hit < 0) {
      place(x, y, r);
      placed = true;
    } else {
      // roll off it, down to the floor, away from its axis; if another floor grain is in the
      // way, on into the pocket between the two
      double dx = x - b[hit].x, dy = y - b[hit].y;
      dx -= Lx * std::round(dx / Lx);
      const double h = std::sqrt(dx * dx + dy * dy);
      if (h > 1e-9) {
        const double a = 2.0 * std::sqrt(r * b[hit].r) * (1.0 + 1e-9);
        double px = b[hit].x + dx / h * a, py = b[hit].y + dy / h * a;
        int other = -1;
        grid.near(b, std::fmod(px + Lx, Lx), py, [&](int j, double ex, double ey) {
          if (j != hit && other < 0 && ex * ex + ey * ey < 4.0 * r * b[j].r * (1.0 - 1e-12)) other = j;
        });
        bool try_here = other < 0;
        if (other >= 0) {
          // the circles of centres touching `hit` (radius a) and `other` (radius c) on the floor
          double ox = b[other].x - b[hit].x, oy = b[other].y - b[hit].y;
          ox -= Lx * std::round(ox / Lx);
          const double c = 2.0 * std::sqrt(r * b[other].r) * (1.0 + 1e-9);
          const double dd = std::sqrt(ox * ox + oy * oy);
          if (dd > 1e-9 && dd < a + c && dd > std::fabs(a - c)) {
            const double along = (a * a - c * c + dd * dd) / (2.0 * dd);
            const double across = std::sqrt(std::max(0.0, a * a - along * along));
            const double ux = ox / dd, uy = oy / dd;
            const double q1x = b[hit].x + along * ux - across * uy, q1y = b[hit].y + along * uy + across * ux;
            const double q2x = b[hit].x + along * ux + across * uy, q2y = b[hit].y + along * uy - across * ux;
            const bool first = (q1x - px) * (q1x - px) + (q1y - py) * (q1y - py) <=
                               (q2x - px) * (q2x - px) + (q2y - py) * (q2y - py);
            px = first ? q1x : q2x;
            py = first ? q1y : q2y;
            try_here = true;
          }
        }
        if (try_here && py >= -hw + r && py <= hw - r) {
          const double xw = std::fmod(std::fmod(px, Lx) + Lx, Lx);
          if (free_at(xw, py, r)) {
            place(xw, py, r);
            placed = true;
          }
        }
      }
    }
    if (placed) {
      ++out.rained;
      misses = 0;
    } else {
      ++misses;
    }
  }

  // gap fillers: on a grid of spacing s, wherever a smallest grain centred at z = 1/2 (the level
  // of the base grains' centres, which a grain falling through has to cross) would not overlap
  // a base grain, by a margin that covers the points between the grid nodes
  const double s = 0.05, margin = s / std::sqrt(2.0);
  const double y_lo = -hw + r_min, y_hi = hw - r_min;
  const int nyg = std::max(1, static_cast<int>(std::ceil((y_hi - y_lo) / s)));
  const int nxg = std::max(1, static_cast<int>(std::ceil(Lx / s)));
  for (int ix = 0; ix < nxg; ++ix) {
    const double x = Lx * ix / nxg;
    for (int iy = 0; iy <= nyg; ++iy) {
      const double y = y_hi > y_lo ? y_lo + (y_hi - y_lo) * iy / nyg : 0.0;
      bool covered = false;
      grid.near(b, x, y, [&](int j, double dx, double dy) {
        const double reach = r_min + b[j].r, lift = 0.5 - b[j].r;
        const double rho = std::sqrt(reach * reach - lift * lift) - margin;
        covered = covered || (rho > 0 && dx * dx + dy * dy < rho * rho);
      });
      if (!covered) {
        place(x, y, r_min);
        ++out.fillers;
      }
    }
  }
  return out;
}

std::shared_ptr<const PouredBase> poured_base(const GeometrySpec& g, std::uint64_t seed) {
  using Key = std::tuple<double, double, double, std::uint64_t>;
  static std::mutex mutex;
  static std::map<Key, std::shared_ptr<const PouredBase>> cache;
  static std::vector<Key> order;  // oldest first
  constexpr std::size_t kKeep = 64;
  const Key key{g.W, g.Lx, g.polydispersity, seed};
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (order.size() >= kKeep) {
    cache.erase(order.front());
    order.erase(order.begin());
  }
  auto base = std::make_shared<const PouredBase>(pour_base(g, seed));
  order.push_back(key);
  return cache.emplace(key, std::move(base)).first->second;
}

std::int64_t base_grain_count(const Spec& spec) {
  if (spec.geometry.base == "lattice") return base_grain_count(spec.geometry);
  return static_cast<std::int64_t>(poured_base(spec.geometry, spec.seed)->grains.size());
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

  // bumpy base: poured (grains touching z = 0), or a jittered triangular lattice of spacing
  // d in x whose rows span the whole gap (row spacing at most sqrt(3)/2 d), each grain
  // touching z = 0; no hole, not even beside a sidewall, lets the smallest grain through
  if (g.base == "poured") {
    const std::shared_ptr<const PouredBase> base = poured_base(g, spec.seed);
    for (const BaseGrain& b : base->grains) parts.add(b.x, b.y, b.r, b.r, true);
  } else {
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
