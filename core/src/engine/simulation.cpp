#include "chute/engine/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "chute/contact/law.hpp"
#include "pair_lanes.hpp"
#include "spin_barrier.hpp"

namespace chute {

using namespace detail;

namespace {
inline std::uint64_t spring_bits(double a, double b, double c) {
  return std::bit_cast<std::uint64_t>(a) | std::bit_cast<std::uint64_t>(b) | std::bit_cast<std::uint64_t>(c);
}
inline bool nonzero(double a, double b, double c) { return spring_bits(a, b, c) != 0; }
}  // namespace

Simulation::Simulation(Particles particles, EngineParams params)
    : p_(std::move(particles)), params_(params) {
  if (params_.threads < 1) throw std::invalid_argument("threads must be >= 1");
  if (!(params_.dt > 0)) throw std::invalid_argument("dt must be > 0");
  zeta_ = damping_ratio(params_.material.en);
#if CHUTE_PAIR_LANES_AVX2
  wide_ = params_.wide_lanes && have_avx2();
#endif
  nl_.set_wide_search(params_.wide_lanes);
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

int Simulation::lanes() const { return wide_ ? 4 : (CHUTE_PAIR_LANES ? 2 : 1); }

void Simulation::set_stiffness(double kn) {
  if (!(kn > 0)) throw std::invalid_argument("kn must be > 0");
  params_.material.kn = kn;
  kt_ = kn * params_.material.kt_over_kn;
}

void Simulation::set_dt(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("dt must be > 0");
  params_.dt = dt;
}

void Simulation::set_skin(double skin) {
  if (!(skin > 0)) throw std::invalid_argument("skin must be > 0");
  params_.skin = skin;
  rebuild_due_ = true;
}

void Simulation::restart_clock() {
  step_ = 0;
  time_ = 0;
  std::fill(p_.image_x.begin(), p_.image_x.end(), 0);
}

namespace {
// the fields a state keeps of the list, which NeighbourList and ContactState both name
template <class To, class From>
void copy_contacts(To& to, const From& from) {
  to.offset = from.offset;
  to.partner = from.partner;
  to.xi_x = from.xi_x;
  to.xi_y = from.xi_y;
  to.xi_z = from.xi_z;
  to.ref_x = from.ref_x;
  to.ref_y = from.ref_y;
  to.ref_z = from.ref_z;
  to.part_begin = from.part_begin;
  to.skin = from.skin;
  to.builds = from.builds;
}
}  // namespace

EngineState Simulation::export_state() const {
  EngineState s;
  s.particles = p_;
  copy_contacts(s.contacts, nl_);
  s.walls = wall_;
  s.time = time_;
  s.step = step_;
  s.gravity = params_.gravity;
  s.engine_dt = params_.dt;
  s.kn = params_.material.kn;
  s.threads = params_.threads;
  s.touching = contacts_;
  return s;
}

void Simulation::restore(const EngineState& s) {
  if (s.particles.n != p_.n || s.particles.n_frozen != p_.n_frozen) {
    throw std::invalid_argument("restore: the state holds " + std::to_string(s.particles.n) + " grains (" +
                                std::to_string(s.particles.n_frozen) + " in the base), this engine " +
                                std::to_string(p_.n) + " (" + std::to_string(p_.n_frozen) + ")");
  }
  if (s.threads < 1 || s.contacts.part_begin.size() != static_cast<std::size_t>(s.threads) + 1) {
    throw std::invalid_argument("restore: the partitions do not match the thread count");
  }
  if (s.threads != params_.threads) set_threads(s.threads);
  p_ = s.particles;
  copy_contacts(nl_, s.contacts);
  nl_.index_partitions();
  wall_ = s.walls;
  step_ = s.step;
  time_ = s.time;
  params_.gravity = s.gravity;
  set_dt(s.engine_dt);
  set_stiffness(s.kn);
  contacts_ = s.touching;
  rebuild_due_ = s.contacts.skin != params_.skin;
}

void Simulation::set_threads(int threads) {
  if (threads < 1) throw std::invalid_argument("threads must be >= 1");
  params_.threads = threads;
  loads_.resize(static_cast<std::size_t>(threads));
  for (auto& b : loads_) b.assign(p_.n, Load{});
  part_contacts_.assign(static_cast<std::size_t>(threads), 0);
  skipped_.assign(static_cast<std::size_t>(threads), std::vector<std::uint32_t>(p_.n / 4 + 1));
  worst_.assign(static_cast<std::size_t>(threads), ThreadWorst{});
  spread_.assign(static_cast<std::size_t>(threads), ThreadSpread{});
}

void Simulation::refresh_forces() {
  nl_.build(p_, params_.box, params_.skin, params_.threads);
  pack_all();
  forces(false);
}

void Simulation::require_partitions() const {
  const std::size_t parts = static_cast<std::size_t>(params_.threads);
  if (nl_.part_begin.size() != parts + 1 || nl_.shared.size() != p_.n || nl_.shared_begin.size() != parts + 1) {
    throw std::logic_error("Simulation: the neighbour list's partitions are not indexed (index_partitions)");
  }
}

void Simulation::run(std::uint64_t steps) {
  if (steps == 0) return;
  const int parts = params_.threads;
  if (parts == 1) {
    for (std::uint64_t s = 0; s < steps; ++s) step_alone();
    return;
  }
  require_partitions();
  SpinBarrier barrier;
#pragma omp parallel num_threads(parts)
  {
    const int tid = omp_get_thread_num();
    const int nth = omp_get_num_threads();
    for (std::uint64_t s = 0; s < steps; ++s) step_in_team(tid, nth, barrier);
  }
  for (std::uint64_t s = 0; s < steps; ++s) {
    ++step_;
    time_ += params_.dt;
  }
  contacts_ = 0;
  for (std::size_t c : part_contacts_) contacts_ += c;
}

void Simulation::step_alone() {
  const double worst = kick_and_drift(0, 1);
  if (rebuild_due_ || (beyond_half_skin(worst) && !list_holds(0, 1, nullptr))) {
    nl_.build(p_, params_.box, params_.skin, 1);
    rebuild_due_ = false;
  }
  forces(true);
  ++step_;
  time_ += params_.dt;
}

// Three meetings a step: after the drift (every thread then sees the largest
// displacement, and all rebuild or none), after the pair loops, and at the end.
void Simulation::step_in_team(int tid, int nth, SpinBarrier& barrier) {
  worst_[static_cast<std::size_t>(tid)].disp2 = kick_and_drift(tid, nth);
  barrier.wait(nth);
  double worst = 0;
  for (int t = 0; t < nth; ++t) worst = std::max(worst, worst_[static_cast<std::size_t>(t)].disp2);
  if (rebuild_due_ || (beyond_half_skin(worst) && !list_holds(tid, nth, &barrier))) {
    nl_.build_in_team(p_, params_.box, params_.skin, params_.threads);  // ends with the team met
    if (tid == 0) rebuild_due_ = false;  // read again after the next step's first meeting
  }
  forces_in_team(true, tid, nth, barrier);
  barrier.wait(nth);
}

// The list holds every pair closer than R_i + R_j + skin at the last build, so a pair it
// lacks can touch only once the displacements d_i, d_j since then differ by more than the
// skin. For any common shift s, |d_i - d_j| <= |d_i - s| + |d_j - s|: the list holds while
// every displacement, a base grain's zero included, lies within skin/2 of s. The usual test takes
// s = 0; the middle of the displacements' range lets a layer that slides as a whole go on
// without a rebuild. Bound first by the corner of the range's box, then, where that is not
// enough, exactly. Both are maxima and minima, so the answer does not depend on the team.
// Minimal-image displacements are only right below half the period: the test gives way
// (rebuild) once a grain has moved a quarter of it.
bool Simulation::list_holds(int tid, int nth, SpinBarrier* barrier) {
  const Particles& p = p_;
  const std::size_t parts = static_cast<std::size_t>(params_.threads);
  auto for_own_grains = [&](auto&& f) {
    for (std::size_t part = static_cast<std::size_t>(tid); part < parts; part += static_cast<std::size_t>(nth)) {
      f(nl_.part_begin[part], nl_.part_begin[part + 1]);
    }
  };
  NeighbourList::Spread mine;
  for_own_grains([&](std::size_t lo, std::size_t hi) { nl_.spread_of(p, params_.box, lo, hi, mine); });
  spread_[static_cast<std::size_t>(tid)].s = mine;
  if (barrier) barrier->wait(nth);
  NeighbourList::Spread all;
  for (int t = 0; t < nth; ++t) all.join(spread_[static_cast<std::size_t>(t)].s);
  const bool base = p.n_frozen > 0;
  if (base) all.join_zero();
  if (all.empty()) return true;  // nothing moves
  if (params_.box.periodic_x && std::max(-all.lo[0], all.hi[0]) >= 0.25 * params_.box.lx) return false;
  double shift[3], corner2 = 0;
  for (int a = 0; a < 3; ++a) {
    shift[a] = 0.5 * (all.lo[a] + all.hi[a]);
    const double half = 0.5 * (all.hi[a] - all.lo[a]);
    corner2 += half * half;
  }
  const double limit2 = half_skin2();
  if (corner2 <= limit2) return true;
  double worst = 0;
  for_own_grains([&](std::size_t lo, std::size_t hi) {
    worst = std::max(worst, nl_.max_shifted_displacement2(p, params_.box, lo, hi, shift));
  });
  if (tid == 0 && base) worst = std::max(worst, shift[0] * shift[0] + shift[1] * shift[1] + shift[2] * shift[2]);
  worst_[static_cast<std::size_t>(tid)].disp2 = worst;
  if (barrier) barrier->wait(nth);
  for (int t = 0; t < nth; ++t) worst = std::max(worst, worst_[static_cast<std::size_t>(t)].disp2);
  return worst <= limit2;
}

void Simulation::pack(std::size_t lo, std::size_t hi) {
  for (std::size_t i = lo; i < hi; ++i) {
    pos_[i] = {p_.x[i], p_.y[i], p_.z[i], p_.radius[i]};
    motion_[i] = {p_.vx[i], p_.vy[i], p_.vz[i], p_.wx[i], p_.wy[i], p_.wz[i], p_.mass[i], 0.0};
  }
}


// first half kick and drift of mobile grain i, with the packed copies refreshed;
// returns its squared displacement since the last neighbour build
[[gnu::always_inline]] inline double Simulation::kick_drift_one(std::size_t i) {
  const double h = 0.5 * params_.dt;
  const double dt = params_.dt;
  const Vec3 g = params_.gravity;
  const Box& box = params_.box;
  Particles& p = p_;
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
  pos_[i] = {x, y, z, p.radius[i]};
  motion_[i] = {vx, vy, vz, wx, wy, wz, p.mass[i], 0.0};
  const double dx = box.wrap_dx(x - nl_.ref_x[i]);
  const double dy = y - nl_.ref_y[i];
  const double dz = z - nl_.ref_z[i];
  return dx * dx + dy * dy + dz * dz;
}

// First half kick and drift of the mobile grains of thread tid's partitions (the grains it
// then finishes, so that each thread mostly reads what it wrote); refreshes the packed copies.
double Simulation::kick_and_drift(int tid, int nth) {
  const Particles& p = p_;
  if (tid == 0) pack(0, p.n_frozen);
  const int parts = params_.threads;
  if (parts == 1) return kick_drift_range(p.n_frozen, p.n, tid);
  double worst = 0;
  for (int part = tid; part < parts; part += nth) {
    const std::size_t lo = std::max(nl_.part_begin[static_cast<std::size_t>(part)], p.n_frozen);
    const std::size_t hi = std::max(nl_.part_begin[static_cast<std::size_t>(part) + 1], p.n_frozen);
    worst = std::max(worst, kick_drift_range(lo, hi, tid));
  }
  return worst;
}

// Mobile grains [lo, hi): four (AVX2) or two (SSE2) at a time, lane for lane the arithmetic
// of kick_drift_one; a group in which a grain crosses the periodic boundary is redone one
// grain at a time.
double Simulation::kick_drift_range(std::size_t lo, std::size_t hi, [[maybe_unused]] int tid) {
  double worst = 0;
  std::size_t i = lo;
#if CHUTE_PAIR_LANES
  Particles& p = p_;
  PosRad* pos = pos_.data();
  Motion* mot = motion_.data();
  const bool periodic = params_.box.periodic_x;
  const DriftStep step{0.5 * params_.dt, params_.dt, params_.gravity.x, params_.gravity.y, params_.gravity.z,
                       params_.box.lx, periodic};
  const GrainArrays a{p.x.data(), p.y.data(), p.z.data(), p.vx.data(), p.vy.data(), p.vz.data(), p.wx.data(),
      p.wy.data(), p.wz.data(), p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data(),
      p.inv_mass.data(), p.inv_inertia.data(), p.radius.data(), p.mass.data(), nl_.ref_x.data(),
      nl_.ref_y.data(), nl_.ref_z.data(), &pos[0].x, &mot[0].vx};
#if CHUTE_PAIR_LANES_AVX2
  if (wide_) {
    const std::size_t groups = (hi - lo) / 4;
    std::uint32_t* skipped = skipped_[static_cast<std::size_t>(tid)].data();
    const std::size_t ns = kick_drift_avx2(a, step, lo, groups, skipped, worst);
    for (std::size_t s = 0; s < ns; ++s) {
      for (std::size_t q = 0; q < 4; ++q) worst = std::max(worst, kick_drift_one(skipped[s] + q));
    }
    i = lo + 4 * groups;
  } else
#endif
  {
    const DriftLanes<Lane2> lanes(step);
    const Lane2 zero = _mm_setzero_pd();
    Lane2 w2 = zero;
    for (; i + 2 <= hi; i += 2) {
      const Lane2 x = drifted_x(a, lanes, i);
      if (periodic && _mm_movemask_pd(_mm_or_pd(x >= lanes.lx, x < zero)) != 0) {
        worst = std::max(worst, kick_drift_one(i));
        worst = std::max(worst, kick_drift_one(i + 1));
        continue;
      }
      const Drifted<Lane2> d = kick_drift_lanes(a, lanes, i, x);
      double* pa = &pos[i].x;
      double* pb = &pos[i + 1].x;
      _mm_store_pd(pa, _mm_unpacklo_pd(d.x, d.y)); _mm_store_pd(pa + 2, _mm_unpacklo_pd(d.z, d.r));
      _mm_store_pd(pb, _mm_unpackhi_pd(d.x, d.y)); _mm_store_pd(pb + 2, _mm_unpackhi_pd(d.z, d.r));
      double* ma = &mot[i].vx;
      double* mb = &mot[i + 1].vx;
      _mm_store_pd(ma, _mm_unpacklo_pd(d.vx, d.vy)); _mm_store_pd(ma + 2, _mm_unpacklo_pd(d.vz, d.wx));
      _mm_store_pd(ma + 4, _mm_unpacklo_pd(d.wy, d.wz)); _mm_store_pd(ma + 6, _mm_unpacklo_pd(d.m, zero));
      _mm_store_pd(mb, _mm_unpackhi_pd(d.vx, d.vy)); _mm_store_pd(mb + 2, _mm_unpackhi_pd(d.vz, d.wx));
      _mm_store_pd(mb + 4, _mm_unpackhi_pd(d.wy, d.wz)); _mm_store_pd(mb + 6, _mm_unpackhi_pd(d.m, zero));
      w2 = _mm_max_pd(d.disp2, w2);
    }
    worst = std::max({worst, w2[0], w2[1]});
  }
#endif
  for (; i < hi; ++i) worst = std::max(worst, kick_drift_one(i));
  return worst;
}

// Sidewalls, closing half kick and the stored force and torque of a grain, with the
// particle arrays read once into raw pointers.
struct Simulation::GrainEnd {
  Simulation& sim;
  std::size_t nf;
  bool walls, kick;
  double hw, h;
  Vec3 g;
  const double *y, *radius, *inv_mass, *inv_inertia;
  double *vx, *vy, *vz, *wx, *wy, *wz, *fx, *fy, *fz, *tx, *ty, *tz;
  double *lo_x, *lo_y, *lo_z, *hi_x, *hi_y, *hi_z;

  GrainEnd(Simulation& s, bool with_kick)
      : sim(s), nf(s.p_.n_frozen), walls(s.params_.box.walls), kick(with_kick),
        hw(s.params_.box.half_w), h(0.5 * s.params_.dt), g(s.params_.gravity),
        y(s.p_.y.data()), radius(s.p_.radius.data()), inv_mass(s.p_.inv_mass.data()),
        inv_inertia(s.p_.inv_inertia.data()), vx(s.p_.vx.data()), vy(s.p_.vy.data()),
        vz(s.p_.vz.data()), wx(s.p_.wx.data()), wy(s.p_.wy.data()), wz(s.p_.wz.data()),
        fx(s.p_.fx.data()), fy(s.p_.fy.data()), fz(s.p_.fz.data()), tx(s.p_.tx.data()),
        ty(s.p_.ty.data()), tz(s.p_.tz.data()), lo_x(s.wall_.lo_x.data()), lo_y(s.wall_.lo_y.data()),
        lo_z(s.wall_.lo_z.data()), hi_x(s.wall_.hi_x.data()), hi_y(s.wall_.hi_y.data()),
        hi_z(s.wall_.hi_z.data()) {}

  [[gnu::always_inline]] void operator()(std::size_t i, double f[6]) const {
    if (i >= nf) {
      if (walls) {
        if (hw - std::fabs(y[i]) >= radius[i]) {
          // touches neither wall: forget any spring left from a contact that just ended
          if (nonzero(lo_x[i], lo_y[i], lo_z[i])) lo_x[i] = lo_y[i] = lo_z[i] = 0.0;
          if (nonzero(hi_x[i], hi_y[i], hi_z[i])) hi_x[i] = hi_y[i] = hi_z[i] = 0.0;
        } else {
          sim.wall_force(i, f);
        }
      }
      if (kick) {
        const double im = inv_mass[i];
        const double iI = inv_inertia[i];
        vx[i] += h * (f[0] * im + g.x);
        vy[i] += h * (f[1] * im + g.y);
        vz[i] += h * (f[2] * im + g.z);
        wx[i] += h * f[3] * iI;
        wy[i] += h * f[4] * iI;
        wz[i] += h * f[5] * iI;
      }
    }
    fx[i] = f[0]; fy[i] = f[1]; fz[i] = f[2];
    tx[i] = f[3]; ty[i] = f[4]; tz[i] = f[5];
  }

  // adds row i's own sums to its load and, with `finish`, finishes grain i
  [[gnu::always_inline]] void close_row(Load& l, std::size_t i, double acc[6], bool finish) const {
    if (finish) {
      double f[6] = {l.fx + acc[0], l.fy + acc[1], l.fz + acc[2], l.tx + acc[3], l.ty + acc[4], l.tz + acc[5]};
      l = Load{};
      acc[0] = acc[1] = acc[2] = acc[3] = acc[4] = acc[5] = 0.0;
      (*this)(i, f);
    } else {
      l.fx += acc[0]; l.fy += acc[1]; l.fz += acc[2];
      l.tx += acc[3]; l.ty += acc[4]; l.tz += acc[5];
      acc[0] = acc[1] = acc[2] = acc[3] = acc[4] = acc[5] = 0.0;
    }
  }
};

// The list is read in stretches: (1) the distance test on each listed pair, which
// collects the touching ones (and clears the spring of a pair that has separated);
// (2) the contact law on the collected pairs; (3) the loads, added in list order exactly
// as a single pass over the list would add them.
template <bool kAllOwn, bool kGroups>
std::size_t Simulation::pair_forces(int part, Load* load, bool kick) {
  const bool periodic = params_.box.periodic_x;
  const double lx = params_.box.lx;
  const double half_lx = 0.5 * lx;
  const PairLaw law{params_.material.kn, kt_, params_.material.mu_gg,
                    2.0 * zeta_ * std::sqrt(params_.material.kn), params_.dt};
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
  const std::uint8_t* shared = nl_.shared.data();
  std::size_t touching = 0;
  Batch b;

  // running sums of the row being added up (force, then torque), and the first row not yet added
  double acc[6] = {0, 0, 0, 0, 0, 0};
  std::size_t row = ib;
  const GrainEnd end(*this, kick);
  // with kGroups, rows are closed without finishing their grains, which are finished four
  // at a time; `unfinished` is the first grain not yet finished
  std::size_t unfinished = ib;
  auto finish_one = [&](std::size_t g) {
    if (!kAllOwn && shared[g] != 0) return;
    Load& l = load[g];
    double f[6] = {l.fx, l.fy, l.fz, l.tx, l.ty, l.tz};
    l = Load{};
    end(g, f);
  };
#if CHUTE_PAIR_LANES_AVX2
  const FinishArrays fin{p_.y.data(), p_.radius.data(), p_.inv_mass.data(), p_.inv_inertia.data(), p_.vx.data(),
      p_.vy.data(), p_.vz.data(), p_.wx.data(), p_.wy.data(), p_.wz.data(), p_.fx.data(), p_.fy.data(), p_.fz.data(),
      p_.tx.data(), p_.ty.data(), p_.tz.data(), wall_.lo_x.data(), wall_.lo_y.data(), wall_.lo_z.data(),
      wall_.hi_x.data(), wall_.hi_y.data(), wall_.hi_z.data(), &load[0].fx, kAllOwn ? nullptr : shared,
      p_.n_frozen, params_.box.half_w, 0.5 * params_.dt, params_.gravity.x, params_.gravity.y, params_.gravity.z,
      params_.box.walls, kick};
  std::uint32_t* fallback = skipped_[static_cast<std::size_t>(part)].data();
#endif

  std::size_t i = ib;
  std::size_t k = ib < ie ? off[ib] : 0;
  while (i < ie) {
    // (1) distance tests until the batch is full
    std::size_t m = 0;
    while (i < ie) {
      const PosRad pi = pos[i];
      const std::size_t kend = off[i + 1];
      const std::size_t kstop = std::min(kend, k + (kBatch - m));
      for (; k < kstop; ++k) {
        // every pair is written to the batch, which counts only the touching ones:
        // no branch on the contact test, which goes either way about half the time
        const std::uint32_t j = partner[k];
        // the partner's load is first touched in (3), after the batch: fetch it now
        __builtin_prefetch(load + j, 1);
        const PosRad pj = pos[j];
        double dx = pi.x - pj.x;
        if (periodic) dx = dx > half_lx ? dx - lx : (dx < -half_lx ? dx + lx : dx);
        const double dy = pi.y - pj.y;
        const double dz = pi.z - pj.z;
        const double rsum = pi.r + pj.r;
        const double r2 = dx * dx + dy * dy + dz * dz;
        b.dx[m] = dx; b.dy[m] = dy; b.dz[m] = dz; b.r2[m] = r2;
        b.ri[m] = pi.r; b.rj[m] = pj.r;
        b.k[m] = static_cast<std::uint32_t>(k);
        b.i[m] = static_cast<std::uint32_t>(i);
        b.j[m] = j;
        const bool touch = !(r2 >= rsum * rsum);
        m += touch;
        // a pair that has separated forgets its spring
        const std::uint64_t apart = static_cast<std::uint64_t>(touch) - 1;  // all ones when apart
        if ((spring_bits(sx[k], sy[k], sz[k]) & apart) != 0) sx[k] = sy[k] = sz[k] = 0.0;
      }
      if (k < kend) break;  // batch full inside row i
      ++i;
    }
    touching += m;

    // (2) the contact law
#if CHUTE_PAIR_LANES_AVX2
    if (wide_) {
      static_assert(sizeof(Motion) == 8 * sizeof(double) && offsetof(Motion, m) == 6 * sizeof(double));
      contact_law_avx2(law, b, m, reinterpret_cast<const double*>(mot), p_.n_frozen, sx, sy, sz);
    } else
#endif
#if CHUTE_PAIR_LANES
    {
    if (m & 1) {
      b.dx[m] = b.dx[m - 1]; b.dy[m] = b.dy[m - 1]; b.dz[m] = b.dz[m - 1]; b.r2[m] = b.r2[m - 1];
      b.ri[m] = b.ri[m - 1]; b.rj[m] = b.rj[m - 1];
      b.k[m] = b.k[m - 1]; b.i[m] = b.i[m - 1]; b.j[m] = b.j[m - 1];
    }
    for (std::size_t c = 0; c < m; c += 2) {
      const std::uint32_t ka = b.k[c], kb = b.k[c + 1];
      const Motion& ma = mot[b.i[c]];
      const Motion& mb = mot[b.i[c + 1]];
      const Motion& na = mot[b.j[c]];
      const Motion& nb = mot[b.j[c + 1]];
      GrainContact<Lane2> cl;
      cl.dx = _mm_load_pd(b.dx + c); cl.dy = _mm_load_pd(b.dy + c); cl.dz = _mm_load_pd(b.dz + c);
      cl.r2 = _mm_load_pd(b.r2 + c); cl.ri = _mm_load_pd(b.ri + c); cl.rj = _mm_load_pd(b.rj + c);
      const Lane2 mi = _mm_set_pd(mb.m, ma.m), mj = _mm_set_pd(nb.m, na.m);
      const auto i_frozen = _mm_castsi128_pd(_mm_set_epi64x(b.i[c + 1] < nf ? -1 : 0, b.i[c] < nf ? -1 : 0));
      cl.meff = lane_select(i_frozen, mj, (mi * mj) / (mi + mj));
      cl.vix = _mm_set_pd(mb.vx, ma.vx); cl.viy = _mm_set_pd(mb.vy, ma.vy); cl.viz = _mm_set_pd(mb.vz, ma.vz);
      cl.wix = _mm_set_pd(mb.wx, ma.wx); cl.wiy = _mm_set_pd(mb.wy, ma.wy); cl.wiz = _mm_set_pd(mb.wz, ma.wz);
      cl.vjx = _mm_set_pd(nb.vx, na.vx); cl.vjy = _mm_set_pd(nb.vy, na.vy); cl.vjz = _mm_set_pd(nb.vz, na.vz);
      cl.wjx = _mm_set_pd(nb.wx, na.wx); cl.wjy = _mm_set_pd(nb.wy, na.wy); cl.wjz = _mm_set_pd(nb.wz, na.wz);
      cl.sx = _mm_set_pd(sx[kb], sx[ka]); cl.sy = _mm_set_pd(sy[kb], sy[ka]); cl.sz = _mm_set_pd(sz[kb], sz[ka]);
      grain_contact(law, cl);
      _mm_storeh_pd(sx + kb, cl.sx); _mm_storeh_pd(sy + kb, cl.sy); _mm_storeh_pd(sz + kb, cl.sz);
      _mm_storel_pd(sx + ka, cl.sx); _mm_storel_pd(sy + ka, cl.sy); _mm_storel_pd(sz + ka, cl.sz);
      _mm_store_pd(b.out[0] + c, cl.fx); _mm_store_pd(b.out[1] + c, cl.fy); _mm_store_pd(b.out[2] + c, cl.fz);
      _mm_store_pd(b.out[3] + c, cl.tix); _mm_store_pd(b.out[4] + c, cl.tiy); _mm_store_pd(b.out[5] + c, cl.tiz);
      _mm_store_pd(b.out[6] + c, cl.tjx); _mm_store_pd(b.out[7] + c, cl.tjy); _mm_store_pd(b.out[8] + c, cl.tjz);
    }
    }
#else
    for (std::size_t c = 0; c < m; ++c) {
      const std::uint32_t kc = b.k[c];
      const Motion& mi = mot[b.i[c]];
      const Motion& mj = mot[b.j[c]];
      GrainContact<double> cl;
      cl.dx = b.dx[c]; cl.dy = b.dy[c]; cl.dz = b.dz[c]; cl.r2 = b.r2[c]; cl.ri = b.ri[c]; cl.rj = b.rj[c];
      cl.meff = b.i[c] < nf ? mj.m : mi.m * mj.m / (mi.m + mj.m);
      cl.vix = mi.vx; cl.viy = mi.vy; cl.viz = mi.vz; cl.wix = mi.wx; cl.wiy = mi.wy; cl.wiz = mi.wz;
      cl.vjx = mj.vx; cl.vjy = mj.vy; cl.vjz = mj.vz; cl.wjx = mj.wx; cl.wjy = mj.wy; cl.wjz = mj.wz;
      cl.sx = sx[kc]; cl.sy = sy[kc]; cl.sz = sz[kc];
      grain_contact(law, cl);
      sx[kc] = cl.sx; sy[kc] = cl.sy; sz[kc] = cl.sz;
      const double out[9] = {cl.fx, cl.fy, cl.fz, cl.tix, cl.tiy, cl.tiz, cl.tjx, cl.tjy, cl.tjz};
      for (int q = 0; q < 9; ++q) b.out[q][c] = out[q];
    }
#endif

    // (3) loads in list order
    for (std::size_t c = 0; c < m; ++c) {
      for (; row < b.i[c]; ++row) end.close_row(load[row], row, acc, !kGroups && (kAllOwn || shared[row] == 0));
      acc[0] += b.out[0][c]; acc[1] += b.out[1][c]; acc[2] += b.out[2][c];
      acc[3] -= b.out[3][c]; acc[4] -= b.out[4][c]; acc[5] -= b.out[5][c];
      Load& lj = load[b.j[c]];
      lj.fx -= b.out[0][c]; lj.fy -= b.out[1][c]; lj.fz -= b.out[2][c];
      lj.tx -= b.out[6][c]; lj.ty -= b.out[7][c]; lj.tz -= b.out[8][c];
    }
    // rows before i are complete
    for (; row < i; ++row) end.close_row(load[row], row, acc, !kGroups && (kAllOwn || shared[row] == 0));
#if CHUTE_PAIR_LANES_AVX2
    if constexpr (kGroups) {
      // finish the complete rows four at a time
      const std::size_t groups = (row - unfinished) / 4;
      const std::size_t nb = finish_groups_avx2(fin, unfinished, groups, fallback);
      for (std::size_t q = 0; q < nb; ++q) {
        for (std::size_t g = fallback[q]; g < fallback[q] + 4; ++g) finish_one(g);
      }
      unfinished += 4 * groups;
    }
#endif
  }
  if constexpr (kGroups) {
    for (; unfinished < ie; ++unfinished) finish_one(unfinished);
  }
  return touching;
}

template <bool kAllOwn>
std::size_t Simulation::pair_forces_of(int part, bool kick) {
  Load* load = loads_[static_cast<std::size_t>(part)].data();
  return wide_ ? pair_forces<kAllOwn, true>(part, load, kick) : pair_forces<kAllOwn, false>(part, load, kick);
}

std::size_t Simulation::partition_forces(int part, bool kick) {
  return own_rows(part) ? pair_forces_of<true>(part, kick) : pair_forces_of<false>(part, kick);
}

void Simulation::forces(bool kick) {
  const int parts = params_.threads;
  if (parts == 1) {
    contacts_ = pair_forces_of<true>(0, kick);
    return;
  }
  require_partitions();
  SpinBarrier barrier;
#pragma omp parallel num_threads(parts)
  forces_in_team(kick, omp_get_thread_num(), omp_get_num_threads(), barrier);
  contacts_ = 0;
  for (std::size_t c : part_contacts_) contacts_ += c;
}

void Simulation::forces_in_team(bool kick, int tid, int nth, SpinBarrier& barrier) {
  const int parts = params_.threads;
  for (int part = tid; part < parts; part += nth) {
    part_contacts_[static_cast<std::size_t>(part)] = partition_forces(part, kick);
  }
  barrier.wait(nth);
  // A grain that a row of an earlier partition lists gets loads from partitions 0..t
  // (the list holds partners j > i): sum those in partition order, resetting them, and
  // finish it. Every other grain was finished with its own row. The threads split these
  // grains evenly, whichever partition they are in.
  const GrainEnd end(*this, kick);
  const std::size_t total = nl_.shared_rows.size();
  const std::size_t s0 = total * static_cast<std::size_t>(tid) / static_cast<std::size_t>(nth);
  const std::size_t s1 = total * static_cast<std::size_t>(tid + 1) / static_cast<std::size_t>(nth);
  int part = 0;
  for (std::size_t s = s0; s < s1; ++s) {
    while (s >= nl_.shared_begin[static_cast<std::size_t>(part) + 1]) ++part;
    const std::size_t i = nl_.shared_rows[s];
    Load& l0 = loads_[0][i];
    double f[6] = {l0.fx, l0.fy, l0.fz, l0.tx, l0.ty, l0.tz};
    l0 = Load{};
    for (int q = 1; q <= part; ++q) {
      Load& l = loads_[static_cast<std::size_t>(q)][i];
      f[0] += l.fx; f[1] += l.fy; f[2] += l.fz;
      f[3] += l.tx; f[4] += l.ty; f[5] += l.tz;
      l = Load{};
    }
    end(i, f);
  }
}

// Both sidewalls on mobile grain i, which touches at least one of them (GrainEnd tests),
// added to f = (force, torque); uses the half-step velocities, like the pair forces.
void Simulation::wall_force(std::size_t i, double f[6]) {
  const Particles& p = p_;
  const double hw = params_.box.half_w;
  const double ri = p.radius[i];
  const double y = p.y[i];
  const double kn = params_.material.kn;
  const double mu = params_.material.mu_gw;
  const double gamma = 2.0 * zeta_ * std::sqrt(kn * p.mass[i]);
  for (int side = 0; side < 2; ++side) {
    const double gap = side == 0 ? y + hw : hw - y;  // distance to the wall at -W/2, +W/2
    double& hx = side == 0 ? wall_.lo_x[i] : wall_.hi_x[i];
    double& hy = side == 0 ? wall_.lo_y[i] : wall_.hi_y[i];
    double& hz = side == 0 ? wall_.lo_z[i] : wall_.hi_z[i];
    if (gap >= ri) {
      if (nonzero(hx, hy, hz)) hx = hy = hz = 0.0;
      continue;
    }
    const Vec3 n{0.0, side == 0 ? 1.0 : -1.0, 0.0};  // from the wall towards the grain
    const double delta = ri - gap;
    const Vec3 vi{p.vx[i], p.vy[i], p.vz[i]};
    const double vn = dot(vi, n);
    const double fn = contact::normal_force(kn, gamma, delta, vn);
    const double li = ri - delta;  // lever arm to the contact point on the wall
    const Vec3 vt = contact::slip_velocity(vi, n, li * Vec3{p.wx[i], p.wy[i], p.wz[i]});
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

