#include "chute/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chute/contact/normal.hpp"
#include "chute/contact/tangential.hpp"

namespace chute {

Simulation::Simulation(Particles particles, EngineParams params)
    : p_(std::move(particles)), params_(params) {
  if (params_.threads < 1) throw std::invalid_argument("threads must be >= 1");
  if (!(params_.dt > 0)) throw std::invalid_argument("dt must be > 0");
  zeta_ = damping_ratio(params_.material.en);
  kt_ = params_.material.kn * params_.material.kt_over_kn;
  const std::size_t n = p_.n;
  for (auto* a : {&wall_.lo_x, &wall_.lo_y, &wall_.lo_z, &wall_.hi_x, &wall_.hi_y, &wall_.hi_z}) {
    a->assign(n, 0.0);
  }
  pos_.resize(n);
  motion_.resize(n);
  set_threads(params_.threads);
  omp_set_dynamic(0);
  refresh_forces();
}

void Simulation::set_stiffness(double kn) {
  if (!(kn > 0)) throw std::invalid_argument("kn must be > 0");
  params_.material.kn = kn;
  kt_ = kn * params_.material.kt_over_kn;
}

void Simulation::set_dt(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("dt must be > 0");
  params_.dt = dt;
}

void Simulation::set_threads(int threads) {
  if (threads < 1) throw std::invalid_argument("threads must be >= 1");
  params_.threads = threads;
  loads_.resize(static_cast<std::size_t>(threads));
  for (auto& b : loads_) b.assign(p_.n, Load{});
  part_contacts_.assign(static_cast<std::size_t>(threads), 0);
}

void Simulation::refresh_forces() {
  nl_.build(p_, params_.box, params_.skin, params_.threads);
  pack_all();
  forces(false);
}

void Simulation::step() {
  kick_and_drift();
  const double half_skin = 0.5 * params_.skin;
  if (max_disp2_ > half_skin * half_skin) nl_.build(p_, params_.box, params_.skin, params_.threads);
  forces(true);
  ++step_;
  time_ += params_.dt;
}

void Simulation::pack_all() {
  for (std::size_t i = 0; i < p_.n; ++i) {
    pos_[i] = {p_.x[i], p_.y[i], p_.z[i], p_.radius[i]};
    motion_[i] = {p_.vx[i], p_.vy[i], p_.vz[i], p_.wx[i], p_.wy[i], p_.wz[i], p_.mass[i], 0.0};
  }
}

// first half kick and drift, fused; refreshes the packed copies and tracks the
// largest displacement since the last neighbour build
void Simulation::kick_and_drift() {
  const double h = 0.5 * params_.dt;
  const double dt = params_.dt;
  const Vec3 g = params_.gravity;
  const Box box = params_.box;
  Particles& p = p_;
  const NeighbourList& nl = nl_;
  PosRad* pos = pos_.data();
  Motion* mot = motion_.data();
  for (std::size_t i = 0; i < p.n_frozen; ++i) {
    pos[i] = {p.x[i], p.y[i], p.z[i], p.radius[i]};
    mot[i] = {p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i], p.mass[i], 0.0};
  }
  const long long begin = static_cast<long long>(p.n_frozen);
  const long long end = static_cast<long long>(p.n);
  double worst = 0;
#pragma omp parallel for schedule(static) num_threads(params_.threads) reduction(max : worst)
  for (long long ii = begin; ii < end; ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    const double im = p.inv_mass[i];
    const double iI = p.inv_inertia[i];
    const double vx = p.vx[i] + h * (p.fx[i] * im + g.x);
    const double vy = p.vy[i] + h * (p.fy[i] * im + g.y);
    const double vz = p.vz[i] + h * (p.fz[i] * im + g.z);
    const double wx = p.wx[i] + h * p.tx[i] * iI;
    const double wy = p.wy[i] + h * p.ty[i] * iI;
    const double wz = p.wz[i] + h * p.tz[i] * iI;
    p.vx[i] = vx; p.vy[i] = vy; p.vz[i] = vz;
    p.wx[i] = wx; p.wy[i] = wy; p.wz[i] = wz;
    double x = p.x[i] + dt * vx;
    if (box.periodic_x) {
      if (x >= box.lx) { x -= box.lx; ++p.image_x[i]; }
      else if (x < 0.0) {
        x += box.lx;
        --p.image_x[i];
        if (x >= box.lx) x = 0.0;  // x was -0 or a tiny negative: stay inside [0, lx)
      }
    }
    const double y = p.y[i] + dt * vy;
    const double z = p.z[i] + dt * vz;
    p.x[i] = x; p.y[i] = y; p.z[i] = z;
    pos[i] = {x, y, z, p.radius[i]};
    mot[i] = {vx, vy, vz, wx, wy, wz, p.mass[i], 0.0};
    const double dx = box.wrap_dx(x - nl.ref_x[i]);
    const double dy = y - nl.ref_y[i];
    const double dz = z - nl.ref_z[i];
    worst = std::max(worst, dx * dx + dy * dy + dz * dz);
  }
  max_disp2_ = worst;
}

void Simulation::forces(bool kick) {
  const int parts = params_.threads;
  const std::size_t n = p_.n;
  const double h = 0.5 * params_.dt;
  const Vec3 g = params_.gravity;
#pragma omp parallel num_threads(parts)
  {
    const int tid = omp_get_thread_num();
    const int nth = omp_get_num_threads();
    for (int part = tid; part < parts; part += nth) {
      Load* load = loads_[static_cast<std::size_t>(part)].data();
      std::fill(load, load + n, Load{});
      std::size_t c = 0;
      pair_forces(part, load, c);
      part_contacts_[static_cast<std::size_t>(part)] = c;
    }
#pragma omp barrier
    // sum the partitions' buffers in partition order, add the sidewalls, close the kick
#pragma omp for schedule(static)
    for (long long ii = 0; ii < static_cast<long long>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      double f[6] = {0, 0, 0, 0, 0, 0};
      for (int part = 0; part < parts; ++part) {
        const Load& l = loads_[static_cast<std::size_t>(part)][i];
        f[0] += l.fx; f[1] += l.fy; f[2] += l.fz;
        f[3] += l.tx; f[4] += l.ty; f[5] += l.tz;
      }
      if (i >= p_.n_frozen) {
        if (params_.box.walls) wall_force(i, f);
        if (kick) {
          const double im = p_.inv_mass[i];
          const double iI = p_.inv_inertia[i];
          p_.vx[i] += h * (f[0] * im + g.x);
          p_.vy[i] += h * (f[1] * im + g.y);
          p_.vz[i] += h * (f[2] * im + g.z);
          p_.wx[i] += h * f[3] * iI;
          p_.wy[i] += h * f[4] * iI;
          p_.wz[i] += h * f[5] * iI;
        }
      }
      p_.fx[i] = f[0]; p_.fy[i] = f[1]; p_.fz[i] = f[2];
      p_.tx[i] = f[3]; p_.ty[i] = f[4]; p_.tz[i] = f[5];
    }
  }
  contacts_ = 0;
  for (std::size_t c : part_contacts_) contacts_ += c;
}

void Simulation::pair_forces(int part, Load* load, std::size_t& contacts) {
  const Box box = params_.box;
  const double kn = params_.material.kn;
  const double kt = kt_;
  const double mu = params_.material.mu_gg;
  const double two_zeta_sqrt_kn = 2.0 * zeta_ * std::sqrt(kn);
  const double dt = params_.dt;
  const std::size_t nf = p_.n_frozen;
  const std::size_t ib = nl_.part_begin[static_cast<std::size_t>(part)];
  const std::size_t ie = nl_.part_begin[static_cast<std::size_t>(part) + 1];
  const std::uint32_t* off = nl_.offset.data();
  const std::uint32_t* partner = nl_.partner.data();
  const PosRad* pos = pos_.data();
  const Motion* mot = motion_.data();
  double* sx = nl_.xi_x.data();
  double* sy = nl_.xi_y.data();
  double* sz = nl_.xi_z.data();
  std::size_t touching = 0;

  for (std::size_t i = ib; i < ie; ++i) {
    const PosRad pi = pos[i];
    const Motion& mi_ = mot[i];
    const Vec3 vi{mi_.vx, mi_.vy, mi_.vz};
    const Vec3 wi{mi_.wx, mi_.wy, mi_.wz};
    const double mi = mi_.m;
    const bool i_frozen = i < nf;
    Vec3 fi{}, ti{};
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = partner[k];
      const PosRad pj = pos[j];
      const Vec3 d{box.wrap_dx(pi.x - pj.x), pi.y - pj.y, pi.z - pj.z};
      const double rsum = pi.r + pj.r;
      const double r2 = norm2(d);
      if (r2 >= rsum * rsum) {
        if (sx[k] != 0.0 || sy[k] != 0.0 || sz[k] != 0.0) sx[k] = sy[k] = sz[k] = 0.0;
        continue;
      }
      ++touching;
      const Motion& mj_ = mot[j];
      const double r = std::sqrt(r2);
      const Vec3 n = (1.0 / r) * d;
      const double delta = rsum - r;
      const double mj = mj_.m;
      const double meff = i_frozen ? mj : mi * mj / (mi + mj);
      const Vec3 vij = vi - Vec3{mj_.vx, mj_.vy, mj_.vz};
      const double vn = dot(vij, n);
      const double fn = contact::normal_force(kn, two_zeta_sqrt_kn * std::sqrt(meff), delta, vn);
      // lever arms reach the contact point, so that they add up to |r_ij|
      const double li = pi.r - 0.5 * delta;
      const double lj = pj.r - 0.5 * delta;
      const Vec3 rot = li * wi + lj * Vec3{mj_.wx, mj_.wy, mj_.wz};
      const Vec3 vt = vij - vn * n - cross(rot, n);
      Vec3 spring{sx[k], sy[k], sz[k]};
      const Vec3 ft = contact::tangential_force(spring, n, vt, kt, mu, std::fabs(fn), dt);
      sx[k] = spring.x; sy[k] = spring.y; sz[k] = spring.z;
      const Vec3 f = fn * n + ft;
      const Vec3 nxft = cross(n, ft);
      fi += f;
      ti -= li * nxft;
      Load& lj_ = load[j];
      lj_.fx -= f.x; lj_.fy -= f.y; lj_.fz -= f.z;
      lj_.tx -= lj * nxft.x; lj_.ty -= lj * nxft.y; lj_.tz -= lj * nxft.z;
    }
    Load& l = load[i];
    l.fx += fi.x; l.fy += fi.y; l.fz += fi.z;
    l.tx += ti.x; l.ty += ti.y; l.tz += ti.z;
  }
  contacts = touching;
}

// Both sidewalls on mobile grain i, added to f = (force, torque); uses the
// half-step velocities, like the pair forces.
void Simulation::wall_force(std::size_t i, double f[6]) {
  const Particles& p = p_;
  const double hw = params_.box.half_w;
  const double ri = p.radius[i];
  const double y = p.y[i];
  if (hw - std::fabs(y) >= ri) {
    // touches neither wall: forget any spring left from a contact that just ended
    if (wall_.lo_x[i] != 0.0 || wall_.lo_y[i] != 0.0 || wall_.lo_z[i] != 0.0) {
      wall_.lo_x[i] = wall_.lo_y[i] = wall_.lo_z[i] = 0.0;
    }
    if (wall_.hi_x[i] != 0.0 || wall_.hi_y[i] != 0.0 || wall_.hi_z[i] != 0.0) {
      wall_.hi_x[i] = wall_.hi_y[i] = wall_.hi_z[i] = 0.0;
    }
    return;
  }
  const double kn = params_.material.kn;
  const double mu = params_.material.mu_gw;
  const double gamma = 2.0 * zeta_ * std::sqrt(kn * p.mass[i]);
  for (int side = 0; side < 2; ++side) {
    const double gap = side == 0 ? y + hw : hw - y;  // distance to the wall at -W/2, +W/2
    double& hx = side == 0 ? wall_.lo_x[i] : wall_.hi_x[i];
    double& hy = side == 0 ? wall_.lo_y[i] : wall_.hi_y[i];
    double& hz = side == 0 ? wall_.lo_z[i] : wall_.hi_z[i];
    if (gap >= ri) {
      if (hx != 0.0 || hy != 0.0 || hz != 0.0) hx = hy = hz = 0.0;
      continue;
    }
    const Vec3 n{0.0, side == 0 ? 1.0 : -1.0, 0.0};  // from the wall towards the grain
    const double delta = ri - gap;
    const Vec3 vi{p.vx[i], p.vy[i], p.vz[i]};
    const double vn = dot(vi, n);
    const double fn = contact::normal_force(kn, gamma, delta, vn);
    const double li = ri - delta;  // lever arm to the contact point on the wall
    const Vec3 rot = li * Vec3{p.wx[i], p.wy[i], p.wz[i]};
    const Vec3 vt = vi - vn * n - cross(rot, n);
    Vec3 spring{hx, hy, hz};
    const Vec3 ft = contact::tangential_force(spring, n, vt, kt_, mu, std::fabs(fn), params_.dt);
    hx = spring.x; hy = spring.y; hz = spring.z;
    const Vec3 nxft = cross(n, ft);
    f[0] += fn * n.x + ft.x; f[1] += fn * n.y + ft.y; f[2] += fn * n.z + ft.z;
    f[3] -= li * nxft.x; f[4] -= li * nxft.y; f[5] -= li * nxft.z;
  }
}

double Simulation::kinetic_energy() const {
  double e = 0;
  for (std::size_t i = p_.n_frozen; i < p_.n; ++i) {
    const double v2 = p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i] + p_.vz[i] * p_.vz[i];
    const double w2 = p_.wx[i] * p_.wx[i] + p_.wy[i] * p_.wy[i] + p_.wz[i] * p_.wz[i];
    e += 0.5 * p_.mass[i] * v2 + 0.5 * w2 / p_.inv_inertia[i];
  }
  return e;
}

Simulation::OverlapStats Simulation::overlaps() const {
  OverlapStats st;
  double sum = 0;
  for (std::size_t i = 0; i < p_.n; ++i) {
    for (std::uint32_t k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
      const std::uint32_t j = nl_.partner[k];
      const double dx = params_.box.wrap_dx(p_.x[i] - p_.x[j]);
      const double dy = p_.y[i] - p_.y[j], dz = p_.z[i] - p_.z[j];
      const double delta = p_.radius[i] + p_.radius[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
      if (delta <= 0) continue;
      ++st.contacts;
      sum += delta;
      if (delta > st.max) { st.max = delta; st.i = i; st.j = j; }
    }
  }
  st.mean = st.contacts ? sum / static_cast<double>(st.contacts) : 0.0;
  return st;
}

double Simulation::outflow_mass() const {
  double m = 0;
  for (std::size_t i = p_.n_frozen; i < p_.n; ++i) m += p_.mass[i] * p_.image_x[i];
  return m;
}

}  // namespace chute

