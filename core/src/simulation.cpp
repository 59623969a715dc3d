#include "chute/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chute/contact/normal.hpp"
#include "chute/contact/tangential.hpp"

namespace chute {

namespace {
constexpr int kBufferArrays = 6;  // fx fy fz tx ty tz
}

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
  buffers_.resize(static_cast<std::size_t>(params_.threads - 1));
  for (auto& b : buffers_) b.assign(kBufferArrays * n, 0.0);
  part_contacts_.assign(static_cast<std::size_t>(params_.threads), 0);
  omp_set_dynamic(0);
  nl_.build(p_, params_.box, params_.skin, params_.threads);
  compute_forces();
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

void Simulation::refresh_forces() {
  nl_.build(p_, params_.box, params_.skin, params_.threads);
  compute_forces();
}

void Simulation::step() {
  kick_and_drift();
  const double half_skin = 0.5 * params_.skin;
  if (max_disp2_ > half_skin * half_skin) nl_.build(p_, params_.box, params_.skin, params_.threads);
  compute_forces();
  finish_kick();
  ++step_;
  time_ += params_.dt;
}

// first half kick and drift, fused; tracks the largest displacement since the last build
void Simulation::kick_and_drift() {
  const double h = 0.5 * params_.dt;
  const double dt = params_.dt;
  const Vec3 g = params_.gravity;
  const Box box = params_.box;
  Particles& p = p_;
  const NeighbourList& nl = nl_;
  const long long begin = static_cast<long long>(p.n_frozen);
  const long long end = static_cast<long long>(p.n);
  double worst = 0;
#pragma omp parallel for schedule(static) num_threads(params_.threads) reduction(max : worst)
  for (long long ii = begin; ii < end; ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    const double im = p.inv_mass[i];
    const double ii_ = p.inv_inertia[i];
    p.vx[i] += h * (p.fx[i] * im + g.x);
    p.vy[i] += h * (p.fy[i] * im + g.y);
    p.vz[i] += h * (p.fz[i] * im + g.z);
    p.wx[i] += h * p.tx[i] * ii_;
    p.wy[i] += h * p.ty[i] * ii_;
    p.wz[i] += h * p.tz[i] * ii_;
    double x = p.x[i] + dt * p.vx[i];
    if (box.periodic_x) {
      if (x >= box.lx) { x -= box.lx; ++p.image_x[i]; }
      else if (x < 0.0) {
        x += box.lx;
        --p.image_x[i];
        if (x >= box.lx) x = 0.0;  // x was -0 or a tiny negative: stay inside [0, lx)
      }
    }
    p.x[i] = x;
    p.y[i] += dt * p.vy[i];
    p.z[i] += dt * p.vz[i];
    const double dx = box.wrap_dx(x - nl.ref_x[i]);
    const double dy = p.y[i] - nl.ref_y[i];
    const double dz = p.z[i] - nl.ref_z[i];
    worst = std::max(worst, dx * dx + dy * dy + dz * dz);
  }
  max_disp2_ = worst;
}

void Simulation::compute_forces() {
  const int parts = params_.threads;
  const std::size_t n = p_.n;
#pragma omp parallel num_threads(parts)
  {
    const int tid = omp_get_thread_num();
    const int nth = omp_get_num_threads();
    for (int part = tid; part < parts; part += nth) {
      double* base[kBufferArrays];
      if (part == 0) {
        double* own[kBufferArrays] = {p_.fx.data(), p_.fy.data(), p_.fz.data(),
                                      p_.tx.data(), p_.ty.data(), p_.tz.data()};
        std::copy(own, own + kBufferArrays, base);
      } else {
        double* b = buffers_[static_cast<std::size_t>(part - 1)].data();
        for (int a = 0; a < kBufferArrays; ++a) base[a] = b + a * n;
      }
      for (int a = 0; a < kBufferArrays; ++a) std::fill(base[a], base[a] + n, 0.0);
      wall_forces(part, base[0], base[1], base[2], base[3], base[4], base[5]);
      std::size_t c = 0;
      pair_forces(part, base[0], base[1], base[2], base[3], base[4], base[5], c);
      part_contacts_[static_cast<std::size_t>(part)] = c;
    }
#pragma omp barrier
    // sum the partitions' buffers into the particle arrays, in partition order
    if (parts > 1) {
#pragma omp for schedule(static)
      for (long long ii = 0; ii < static_cast<long long>(n); ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        double acc[kBufferArrays] = {p_.fx[i], p_.fy[i], p_.fz[i], p_.tx[i], p_.ty[i], p_.tz[i]};
        for (const auto& b : buffers_) {
          for (int a = 0; a < kBufferArrays; ++a) acc[a] += b[a * n + i];
        }
        p_.fx[i] = acc[0]; p_.fy[i] = acc[1]; p_.fz[i] = acc[2];
        p_.tx[i] = acc[3]; p_.ty[i] = acc[4]; p_.tz[i] = acc[5];
      }
    }
  }
  contacts_ = 0;
  for (std::size_t c : part_contacts_) contacts_ += c;
}

void Simulation::finish_kick() {
  const double h = 0.5 * params_.dt;
  const Vec3 g = params_.gravity;
  Particles& p = p_;
  const long long begin = static_cast<long long>(p.n_frozen);
  const long long end = static_cast<long long>(p.n);
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (long long ii = begin; ii < end; ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    const double im = p.inv_mass[i];
    const double ii_ = p.inv_inertia[i];
    p.vx[i] += h * (p.fx[i] * im + g.x);
    p.vy[i] += h * (p.fy[i] * im + g.y);
    p.vz[i] += h * (p.fz[i] * im + g.z);
    p.wx[i] += h * p.tx[i] * ii_;
    p.wy[i] += h * p.ty[i] * ii_;
    p.wz[i] += h * p.tz[i] * ii_;
  }
}

void Simulation::pair_forces(int part, double* fx, double* fy, double* fz, double* tx,
                             double* ty, double* tz, std::size_t& contacts) {
  const Particles& p = p_;
  const Box box = params_.box;
  const double kn = params_.material.kn;
  const double kt = kt_;
  const double mu = params_.material.mu_gg;
  const double two_zeta_sqrt_kn = 2.0 * zeta_ * std::sqrt(kn);
  const double dt = params_.dt;
  const std::size_t nf = p.n_frozen;
  const std::size_t ib = nl_.part_begin[static_cast<std::size_t>(part)];
  const std::size_t ie = nl_.part_begin[static_cast<std::size_t>(part) + 1];
  const std::uint32_t* off = nl_.offset.data();
  const std::uint32_t* partner = nl_.partner.data();
  double* sx = nl_.xi_x.data();
  double* sy = nl_.xi_y.data();
  double* sz = nl_.xi_z.data();
  std::size_t touching = 0;

  for (std::size_t i = ib; i < ie; ++i) {
    const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i];
    const Vec3 vi{p.vx[i], p.vy[i], p.vz[i]};
    const Vec3 wi{p.wx[i], p.wy[i], p.wz[i]};
    const double mi = p.mass[i];
    const bool i_frozen = i < nf;
    Vec3 fi{}, ti{};
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = partner[k];
      const Vec3 d{box.wrap_dx(xi - p.x[j]), yi - p.y[j], zi - p.z[j]};
      const double rsum = ri + p.radius[j];
      const double r2 = norm2(d);
      if (r2 >= rsum * rsum) {
        if (sx[k] != 0.0 || sy[k] != 0.0 || sz[k] != 0.0) sx[k] = sy[k] = sz[k] = 0.0;
        continue;
      }
      ++touching;
      const double r = std::sqrt(r2);
      const Vec3 n = (1.0 / r) * d;
      const double delta = rsum - r;
      const double mj = p.mass[j];
      const double meff = i_frozen ? mj : mi * mj / (mi + mj);
      const Vec3 vij = vi - Vec3{p.vx[j], p.vy[j], p.vz[j]};
      const double vn = dot(vij, n);
      const double fn = contact::normal_force(kn, two_zeta_sqrt_kn * std::sqrt(meff), delta, vn);
      // lever arms reach the contact point, so that they add up to |r_ij|
      const double li = ri - 0.5 * delta;
      const double lj = p.radius[j] - 0.5 * delta;
      const Vec3 rot = li * wi + lj * Vec3{p.wx[j], p.wy[j], p.wz[j]};
      const Vec3 vt = vij - vn * n - cross(rot, n);
      Vec3 spring{sx[k], sy[k], sz[k]};
      const Vec3 ft = contact::tangential_force(spring, n, vt, kt, mu, std::fabs(fn), dt);
      sx[k] = spring.x; sy[k] = spring.y; sz[k] = spring.z;
      const Vec3 f = fn * n + ft;
      const Vec3 nxft = cross(n, ft);
      fi += f;
      ti -= li * nxft;
      fx[j] -= f.x; fy[j] -= f.y; fz[j] -= f.z;
      tx[j] -= lj * nxft.x; ty[j] -= lj * nxft.y; tz[j] -= lj * nxft.z;
    }
    fx[i] += fi.x; fy[i] += fi.y; fz[i] += fi.z;
    tx[i] += ti.x; ty[i] += ti.y; tz[i] += ti.z;
  }
  contacts = touching;
}

void Simulation::wall_forces(int part, double* fx, double* fy, double* fz, double* tx,
                             double* ty, double* tz) {
  if (!params_.box.walls) return;
  const Particles& p = p_;
  const double hw = params_.box.half_w;
  const double kn = params_.material.kn;
  const double kt = kt_;
  const double mu = params_.material.mu_gw;
  const double two_zeta_sqrt_kn = 2.0 * zeta_ * std::sqrt(kn);
  const double dt = params_.dt;
  const std::size_t ib = std::max(nl_.part_begin[static_cast<std::size_t>(part)], p.n_frozen);
  const std::size_t ie = nl_.part_begin[static_cast<std::size_t>(part) + 1];

  for (std::size_t i = ib; i < ie; ++i) {
    const double ri = p.radius[i];
    const double gap_lo = p.y[i] + hw;  // distance to the wall at y = -W/2
    const double gap_hi = hw - p.y[i];  // distance to the wall at y = +W/2
    for (int side = 0; side < 2; ++side) {
      const double gap = side == 0 ? gap_lo : gap_hi;
      double* hx = side == 0 ? &wall_.lo_x[i] : &wall_.hi_x[i];
      double* hy = side == 0 ? &wall_.lo_y[i] : &wall_.hi_y[i];
      double* hz = side == 0 ? &wall_.lo_z[i] : &wall_.hi_z[i];
      if (gap >= ri) {
        if (*hx != 0.0 || *hy != 0.0 || *hz != 0.0) *hx = *hy = *hz = 0.0;
        continue;
      }
      const Vec3 n{0.0, side == 0 ? 1.0 : -1.0, 0.0};  // from the wall towards the grain
      const double delta = ri - gap;
      const Vec3 vi{p.vx[i], p.vy[i], p.vz[i]};
      const double vn = dot(vi, n);
      const double fn =
          contact::normal_force(kn, two_zeta_sqrt_kn * std::sqrt(p.mass[i]), delta, vn);
      const double li = ri - delta;  // lever arm to the contact point on the wall
      const Vec3 rot = li * Vec3{p.wx[i], p.wy[i], p.wz[i]};
      const Vec3 vt = vi - vn * n - cross(rot, n);
      Vec3 spring{*hx, *hy, *hz};
      const Vec3 ft = contact::tangential_force(spring, n, vt, kt, mu, std::fabs(fn), dt);
      *hx = spring.x; *hy = spring.y; *hz = spring.z;
      const Vec3 f = fn * n + ft;
      const Vec3 nxft = cross(n, ft);
      fx[i] += f.x; fy[i] += f.y; fz[i] += f.z;
      tx[i] -= li * nxft.x; ty[i] -= li * nxft.y; tz[i] -= li * nxft.z;
    }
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

double Simulation::outflow_mass() const {
  double m = 0;
  for (std::size_t i = p_.n_frozen; i < p_.n; ++i) m += p_.mass[i] * p_.image_x[i];
  return m;
}

}  // namespace chute

namespace chute {

void Simulation::set_threads(int threads) {
  if (threads < 1) throw std::invalid_argument("threads must be >= 1");
  params_.threads = threads;
  buffers_.resize(static_cast<std::size_t>(threads - 1));
  for (auto& b : buffers_) b.assign(kBufferArrays * p_.n, 0.0);
  part_contacts_.assign(static_cast<std::size_t>(threads), 0);
}

}  // namespace chute
