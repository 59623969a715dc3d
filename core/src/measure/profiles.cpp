#include "chute/measure/profiles.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chute/measure/geometry.hpp"

namespace chute::measure {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// vertical accumulators, per block and slab
enum Vert : std::size_t {
  kVol,       // intersection volume
  kMass,      // mass
  kPx, kPy, kPz,  // momentum
  kLx, kLy, kLz,  // mass-weighted angular velocity
  kNum,       // volume share of mobile grains (number weight)
  kCon,       // number weight x grain–grain contacts
  kConW,      // number weight x sidewall contacts
  kVertFields
};

// transverse accumulators, per cell (whole period). zeta, eta: grain centre offsets from
// the cell centre in units of dz and dy (the regressors of the local mean).
enum Trans : std::size_t {
  kTVol, kTMass,
  kTZ, kTY, kTZZ, kTZY, kTYY,   // sum w zeta, w eta, w zeta^2, w zeta eta, w eta^2
  kTV = 7,                      // per component c: sum w v_c, w v_c zeta, w v_c eta, w v_c^2
  kTLz = kTV + 12,              // sum w w_z
  kTransFields
};

constexpr std::size_t kTransBlockFields = 2;  // mass, momentum x
constexpr std::size_t kOutflowHead = 2;       // t0, M0
constexpr std::size_t kOutflowPerBlock = 3;   // t_end, M_end, samples

// Weighted residual sums of squares of the three velocity components around the
// linear mean a + b zeta + c eta fitted in one transverse cell.
void cell_residuals(const double* s, double out[3]) {
  const double w = s[kTMass];
  out[0] = out[1] = out[2] = 0.0;
  if (!(w > 0)) return;
  const double zb = s[kTZ] / w, yb = s[kTY] / w;
  const double czz = s[kTZZ] / w - zb * zb;
  const double czy = s[kTZY] / w - zb * yb;
  const double cyy = s[kTYY] / w - yb * yb;
  constexpr double eps = 1e-12;
  const double det = czz * cyy - czy * czy;
  const bool both = czz > eps && cyy > eps && det > 1e-9 * czz * cyy;
  for (int c = 0; c < 3; ++c) {
    const double* v = s + kTV + 4 * c;
    const double vb = v[0] / w;
    const double cvz = v[1] / w - vb * zb;
    const double cvy = v[2] / w - vb * yb;
    const double cvv = v[3] / w - vb * vb;
    double explained = 0.0;
    if (both) {
      const double bz = (cyy * cvz - czy * cvy) / det;
      const double by = (czz * cvy - czy * cvz) / det;
      explained = bz * cvz + by * cvy;
    } else if (czz > eps && czz >= cyy) {
      explained = cvz * cvz / czz;
    } else if (cyy > eps) {
      explained = cvy * cvy / cyy;
    }
    out[c] = std::max(0.0, cvv - explained) * w;
  }
}

// The paper's temperature of one slab: the weighted variance of each velocity component
// around the slab's mean, less the part a + b zeta explained by the vertical gradient,
// from the slab's sums over its cells (the cells of a slab share its centre height, so
// their zeta moments add). Returns the residual sums of squares and the slab's mass.
double slab_residuals(const double* trans, std::size_t ny, double out[3]) {
  double w = 0, sz = 0, szz = 0, sv[3] = {0, 0, 0}, svz[3] = {0, 0, 0}, svv[3] = {0, 0, 0};
  for (std::size_t j = 0; j < ny; ++j) {
    const double* c = trans + j * kTransFields;
    w += c[kTMass];
    sz += c[kTZ];
    szz += c[kTZZ];
    for (int k = 0; k < 3; ++k) {
      sv[k] += c[kTV + 4 * k];
      svz[k] += c[kTV + 4 * k + 1];
      svv[k] += c[kTV + 4 * k + 3];
    }
  }
  out[0] = out[1] = out[2] = 0.0;
  if (!(w > 0)) return 0.0;
  const double zb = sz / w, czz = szz / w - zb * zb;
  for (int k = 0; k < 3; ++k) {
    const double vb = sv[k] / w;
    const double cvz = svz[k] / w - vb * zb, cvv = svv[k] / w - vb * vb;
    const double explained = czz > 1e-12 ? cvz * cvz / czz : 0.0;
    out[k] = std::max(0.0, cvv - explained) * w;
  }
  return w;
}

}  // namespace

SamplerConfig sampler_config(const Spec& spec) {
  SamplerConfig c;
  c.W = spec.geometry.W;
  c.Lx = spec.geometry.Lx;
  c.dz = spec.sampling.dz;
  c.dy = spec.sampling.dy;
  c.blocks = 10;
  const double dt = time_step(spec);
  const double steps = std::floor(spec.protocol.t_sample / dt + 0.5);
  c.expected_samples = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(steps / std::max(1, spec.sampling.every)));
  return c;
}

ProfileSampler::ProfileSampler(SamplerConfig config) : cfg_(config) {
  if (!(cfg_.W > 0)) throw std::invalid_argument("sampler: W must be > 0");
  if (!(cfg_.Lx > 0)) throw std::invalid_argument("sampler: Lx must be > 0");
  if (!(cfg_.dz >= 0.01 && cfg_.dz <= 100)) throw std::invalid_argument("sampler: dz must be in [0.01, 100]");
  if (!(cfg_.dy >= 0.01 && cfg_.dy <= std::max(0.01, cfg_.W)))
    throw std::invalid_argument("sampler: dy must be in [0.01, W]");
  if (cfg_.blocks < 1 || cfg_.blocks > 1000) throw std::invalid_argument("sampler: blocks must be in [1, 1000]");
  if (cfg_.expected_samples < 1) throw std::invalid_argument("sampler: expected_samples must be >= 1");
  if (std::isfinite(cfg_.z_lo) && std::isfinite(cfg_.z_hi) && !(cfg_.z_hi > cfg_.z_lo))
    throw std::invalid_argument("sampler: z_hi must be above z_lo");
  blocks_ = cfg_.blocks;
  expected_ = cfg_.expected_samples;
}

void ProfileSampler::on_phase(Phase p, const Simulation& sim) {
  if (p == Phase::sampling && !begun()) begin(sim);
  if (p == Phase::done && begun() && !finished()) finish();
}

void ProfileSampler::begin(const Simulation& sim) {
  if (begun()) throw std::logic_error("sampler: begin called twice");
  const Particles& p = sim.particles();
  const double dz = cfg_.dz;
  double lo = cfg_.z_lo, hi = cfg_.z_hi;
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    double bottom = kInf, top = -kInf;
    for (std::size_t i = 0; i < p.n; ++i) {
      bottom = std::min(bottom, p.z[i] - p.radius[i]);
      top = std::max(top, p.z[i] + p.radius[i]);
    }
    if (p.n == 0) bottom = top = 0.0;
    if (!std::isfinite(lo)) lo = dz * std::floor(bottom / dz + 1e-9);
    if (!std::isfinite(hi)) hi = top + std::max(10.0, 0.25 * (top - lo));
  }
  if (!(hi > lo)) throw std::invalid_argument("sampler: empty grid");
  nz_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil((hi - lo) / dz - 1e-9)));
  ny_ = std::max<std::int64_t>(1, std::llround(cfg_.W / cfg_.dy));
  grid_ = {lo, dz, cfg_.W / static_cast<double>(ny_), cfg_.W, cfg_.Lx};
  const auto B = static_cast<std::size_t>(blocks_);
  const auto nz = static_cast<std::size_t>(nz_), ny = static_cast<std::size_t>(ny_);
  vert_.assign(B * nz * kVertFields, 0.0);
  trans_.assign(nz * ny * kTransFields, 0.0);
  trans_blk_.assign(B * nz * ny * kTransBlockFields, 0.0);
  outflow_.assign(kOutflowHead + kOutflowPerBlock * B, 0.0);
  double m0 = 0;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) m0 += p.mass[i] * p.image_x[i];
  outflow_[0] = sim.time();
  outflow_[1] = m0;
  outside_.assign(3, 0.0);
  double rmax = 0;
  for (std::size_t i = 0; i < p.n; ++i) rmax = std::max(rmax, p.radius[i]);
  const std::size_t span_z = static_cast<std::size_t>(std::ceil(2 * rmax / dz)) + 3;
  const std::size_t span_y = static_cast<std::size_t>(std::ceil(2 * rmax / grid_[2])) + 3;
  zb_.assign(span_z, 0.0);
  ybound_.assign(span_y, 0.0);
  ecorner_.assign(span_z * span_y, 0.0);
  contacts_.assign(p.n, 0);
  wall_contacts_.assign(p.n, 0);
  samples_ = 0;
  finished_ = 0;
  begun_ = 1;
}

void ProfileSampler::finish() {
  if (!begun()) throw std::logic_error("sampler: finish before begin");
  finished_ = 1;
}

std::size_t ProfileSampler::block_of(std::int64_t s) const {
  const std::int64_t b = s * blocks_ / expected_;
  return static_cast<std::size_t>(std::min(b, blocks_ - 1));
}

void ProfileSampler::sample(const Simulation& sim) {
  if (!begun()) throw std::logic_error("sampler: sample before begin");
  if (finished()) throw std::logic_error("sampler: sample after finish");
  const Particles& p = sim.particles();
  const Box& box = sim.params().box;
  if (contacts_.size() < p.n) {  // only on the first sample after a restore
    contacts_.assign(p.n, 0);
    wall_contacts_.assign(p.n, 0);
  }

  // touching pairs from the neighbour list (it holds every pair within reach)
  std::fill(contacts_.begin(), contacts_.begin() + static_cast<std::ptrdiff_t>(p.n), 0);
  std::fill(wall_contacts_.begin(), wall_contacts_.begin() + static_cast<std::ptrdiff_t>(p.n), 0);
  const NeighbourList& nl = sim.neighbours();
  if (nl.offset.size() == p.n + 1) {
    for (std::size_t i = 0; i < p.n; ++i) {
      for (std::uint32_t s = nl.offset[i]; s < nl.offset[i + 1]; ++s) {
        const std::size_t j = nl.partner[s];
        const double dx = box.wrap_dx(p.x[i] - p.x[j]);
        const double dy = p.y[i] - p.y[j];
        const double dzz = p.z[i] - p.z[j];
        const double reach = p.radius[i] + p.radius[j];
        if (dx * dx + dy * dy + dzz * dzz < reach * reach) {
          ++contacts_[i];
          ++contacts_[j];
        }
      }
    }
  }
  if (box.walls) {
    for (std::size_t i = 0; i < p.n; ++i) {
      const double r = p.radius[i];
      wall_contacts_[i] = (p.y[i] - r < -box.half_w ? 1 : 0) + (p.y[i] + r > box.half_w ? 1 : 0);
    }
  }

  const std::size_t b = block_of(samples_);
  double m = 0;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) m += p.mass[i] * p.image_x[i];
  for (std::size_t i = 0; i < p.n; ++i) sample_grain(i, p, b);
  double* ob = outflow_.data() + kOutflowHead + kOutflowPerBlock * b;
  ob[0] = sim.time();
  ob[1] = m;
  ob[2] += 1.0;
  ++samples_;
}

void ProfileSampler::accumulate_transverse(std::size_t cell, std::size_t b, double w, double zeta,
                                           double eta, double vx, double vy, double vz, double wz,
                                           double vol) {
  double* s = trans_.data() + cell * kTransFields;
  s[kTVol] += vol;
  s[kTMass] += w;
  const double wz_ = w * zeta, wy_ = w * eta;
  s[kTZ] += wz_;
  s[kTY] += wy_;
  s[kTZZ] += wz_ * zeta;
  s[kTZY] += wz_ * eta;
  s[kTYY] += wy_ * eta;
  const double v[3] = {vx, vy, vz};
  for (int c = 0; c < 3; ++c) {
    double* t = s + kTV + 4 * c;
    const double wv = w * v[c];
    t[0] += wv;
    t[1] += wv * zeta;
    t[2] += wv * eta;
    t[3] += wv * v[c];
  }
  s[kTLz] += w * wz;
  double* tb = trans_blk_.data() + (b * static_cast<std::size_t>(nz_ * ny_) + cell) * kTransBlockFields;
  tb[0] += w;
  tb[1] += w * vx;
}

void ProfileSampler::sample_grain(std::size_t i, const Particles& p, std::size_t b) {
  const double zlo = grid_[0], dz = grid_[1], dy = grid_[2], hw = 0.5 * grid_[3];
  const std::int64_t nz = nz_, ny = ny_;
  const double r = p.radius[i], zc = p.z[i], yc = p.y[i];
  const double vol = (4.0 / 3.0) * kPi * r * r * r;
  outside_[2] += vol;
  std::int64_t k0 = static_cast<std::int64_t>(std::floor((zc - r - zlo) / dz));
  std::int64_t k1 = static_cast<std::int64_t>(std::floor((zc + r - zlo) / dz));
  if (k0 < 0) {
    outside_[0] += sphere_slab_volume(r, zc, -kInf, zlo);
    k0 = 0;
  }
  if (k1 >= nz) {
    outside_[1] += sphere_slab_volume(r, zc, zlo + static_cast<double>(nz) * dz, kInf);
    k1 = nz - 1;
  }
  if (k0 > k1) return;
  std::int64_t j0 = static_cast<std::int64_t>(std::floor((yc - r + hw) / dy));
  std::int64_t j1 = static_cast<std::int64_t>(std::floor((yc + r + hw) / dy));
  j0 = std::clamp<std::int64_t>(j0, 0, ny - 1);
  j1 = std::clamp<std::int64_t>(j1, 0, ny - 1);
  const std::size_t nk = static_cast<std::size_t>(k1 - k0 + 1);
  const std::size_t nj = static_cast<std::size_t>(j1 - j0 + 1);
  if (zb_.size() < nk + 1 || ybound_.size() < nj + 1) {  // only after a restore
    zb_.resize(std::max(zb_.size(), nk + 1));
    ybound_.resize(std::max(ybound_.size(), nj + 1));
  }
  if (ecorner_.size() < (nk + 1) * (nj + 1)) ecorner_.resize((nk + 1) * (nj + 1));

  // sphere volume below each slab boundary and below each (y, z) corner
  for (std::size_t m = 0; m <= nk; ++m) {
    zb_[m] = sphere_below(r, zlo + static_cast<double>(k0 + static_cast<std::int64_t>(m)) * dz - zc);
  }
  for (std::size_t m = 0; m <= nj; ++m) {
    const std::int64_t j = j0 + static_cast<std::int64_t>(m);
    ybound_[m] = j == 0 ? -kInf : (j == ny ? kInf : -hw + static_cast<double>(j) * dy);
  }
  for (std::size_t mj = 0; mj <= nj; ++mj) {
    const double a = ybound_[mj] - yc;
    double* e = ecorner_.data() + mj * (nk + 1);
    if (a <= -r) {
      std::fill(e, e + nk + 1, 0.0);
    } else if (a >= r) {
      std::copy(zb_.begin(), zb_.begin() + static_cast<std::ptrdiff_t>(nk + 1), e);
    } else {
      for (std::size_t mk = 0; mk <= nk; ++mk) {
        const double bz = zlo + static_cast<double>(k0 + static_cast<std::int64_t>(mk)) * dz - zc;
        e[mk] = sphere_below_corner(r, a, bz);
      }
    }
  }

  const bool frozen = i < p.n_frozen;
  const double vx = frozen ? 0.0 : p.vx[i], vy = frozen ? 0.0 : p.vy[i], vz = frozen ? 0.0 : p.vz[i];
  const double wx = frozen ? 0.0 : p.wx[i], wy = frozen ? 0.0 : p.wy[i], wz = frozen ? 0.0 : p.wz[i];
  const double mass_per_vol = p.mass[i] / vol;
  const double nc = contacts_[i], ncw = wall_contacts_[i];
  const std::size_t nzs = static_cast<std::size_t>(nz), nys = static_cast<std::size_t>(ny);
  double* vb = vert_.data() + b * nzs * kVertFields;
  for (std::size_t mk = 0; mk < nk; ++mk) {
    const std::size_t k = static_cast<std::size_t>(k0) + mk;
    const double sv = zb_[mk + 1] - zb_[mk];
    if (!(sv > 0)) continue;
    const double w = mass_per_vol * sv;
    double* s = vb + k * kVertFields;
    s[kVol] += sv;
    s[kMass] += w;
    s[kPx] += w * vx;
    s[kPy] += w * vy;
    s[kPz] += w * vz;
    s[kLx] += w * wx;
    s[kLy] += w * wy;
    s[kLz] += w * wz;
    if (!frozen) {
      const double f = sv / vol;
      s[kNum] += f;
      s[kCon] += f * nc;
      s[kConW] += f * ncw;
    }
    const double zeta = (zc - (zlo + (static_cast<double>(k) + 0.5) * dz)) / dz;
    for (std::size_t mj = 0; mj < nj; ++mj) {
      const double* e0 = ecorner_.data() + mj * (nk + 1);
      const double* e1 = e0 + (nk + 1);
      const double cv = e1[mk + 1] - e0[mk + 1] - e1[mk] + e0[mk];
      if (!(cv > 0)) continue;
      const std::size_t j = static_cast<std::size_t>(j0) + mj;
      const double eta = (yc - (-hw + (static_cast<double>(j) + 0.5) * dy)) / dy;
      accumulate_transverse(k * nys + j, b, mass_per_vol * cv, zeta, eta, vx, vy, vz, wz, cv);
    }
  }
}

ProfileData ProfileSampler::profiles(int block) const {
  ProfileData d;
  if (!begun()) return d;
  const auto B = static_cast<std::size_t>(blocks_);
  const auto nz = static_cast<std::size_t>(nz_), ny = static_cast<std::size_t>(ny_);
  if (block >= static_cast<int>(B)) throw std::out_of_range("sampler: no such block");
  const double zlo = grid_[0], dz = grid_[1], dy = grid_[2], W = grid_[3], Lx = grid_[4];
  const bool whole = block < 0;
  const std::size_t b_lo = whole ? 0 : static_cast<std::size_t>(block);
  const std::size_t b_hi = whole ? B : b_lo + 1;

  // samples and duration
  double samples = 0;
  for (std::size_t b = b_lo; b < b_hi; ++b) samples += outflow_[kOutflowHead + kOutflowPerBlock * b + 2];
  d.samples = static_cast<std::int64_t>(samples);
  double t_start = outflow_[0], m_start = outflow_[1];
  for (std::size_t b = 0; b < b_lo; ++b) {
    const double* ob = outflow_.data() + kOutflowHead + kOutflowPerBlock * b;
    if (ob[2] > 0) {
      t_start = ob[0];
      m_start = ob[1];
    }
  }
  double t_end = t_start, m_end = m_start;
  for (std::size_t b = b_lo; b < b_hi; ++b) {
    const double* ob = outflow_.data() + kOutflowHead + kOutflowPerBlock * b;
    if (ob[2] > 0) {
      t_end = ob[0];
      m_end = ob[1];
    }
  }
  d.duration = t_end - t_start;
  if (d.duration > 0) d.q_star = (m_end - m_start) / (d.duration * W * kGrainDensity);

  d.z.resize(nz);
  for (std::size_t k = 0; k < nz; ++k) d.z[k] = zlo + (static_cast<double>(k) + 0.5) * dz;
  d.y.resize(ny);
  for (std::size_t j = 0; j < ny; ++j) d.y[j] = -0.5 * W + (static_cast<double>(j) + 0.5) * dy;
  if (d.samples == 0) return d;

  // vertical
  for (auto* a : {&d.nu, &d.vx, &d.vy, &d.vz, &d.wx, &d.wy, &d.wz, &d.Nc, &d.Nc_wall, &d.phi, &d.mass})
    a->assign(nz, kNaN);
  const double slab_norm = samples * W * Lx * dz;
  double q_int = 0;
  for (std::size_t k = 0; k < nz; ++k) {
    double s[kVertFields] = {};
    for (std::size_t b = b_lo; b < b_hi; ++b) {
      const double* src = vert_.data() + (b * nz + k) * kVertFields;
      for (std::size_t f = 0; f < kVertFields; ++f) s[f] += src[f];
    }
    d.nu[k] = s[kVol] / slab_norm;
    d.mass[k] = s[kMass] / samples;
    d.phi[k] = s[kPx] / (kGrainDensity * slab_norm);
    q_int += d.phi[k] * dz;
    if (s[kMass] > 0) {
      d.vx[k] = s[kPx] / s[kMass];
      d.vy[k] = s[kPy] / s[kMass];
      d.vz[k] = s[kPz] / s[kMass];
      d.wx[k] = s[kLx] / s[kMass];
      d.wy[k] = s[kLy] / s[kMass];
      d.wz[k] = s[kLz] / s[kMass];
    }
    if (s[kNum] > 0) {
      d.Nc[k] = s[kCon] / s[kNum];
      d.Nc_wall[k] = s[kConW] / s[kNum];
    }
  }
  d.q_star_integral = q_int;
  const double total_vol = whole ? outside_[2] : 0.0;
  if (whole && total_vol > 0) d.outside_fraction = (outside_[0] + outside_[1]) / total_vol;

  // transverse v_x and nu (every period)
  const double cell_norm = samples * dy * Lx * dz;
  d.t_nu.assign(nz * ny, kNaN);
  d.t_vx.assign(nz * ny, kNaN);
  d.t_mass.assign(nz * ny, 0.0);
  for (std::size_t c = 0; c < nz * ny; ++c) {
    double m = 0, px = 0;
    for (std::size_t b = b_lo; b < b_hi; ++b) {
      const double* tb = trans_blk_.data() + (b * nz * ny + c) * kTransBlockFields;
      m += tb[0];
      px += tb[1];
    }
    d.t_mass[c] = m / samples;
    if (m > 0) d.t_vx[c] = px / m;
    if (whole) d.t_nu[c] = trans_[c * kTransFields + kTVol] / cell_norm;
  }
  if (!whole) {
    // volume per block is not kept per cell; the mass share gives it exactly
    for (std::size_t c = 0; c < nz * ny; ++c) d.t_nu[c] = d.t_mass[c] * samples / (kGrainDensity * cell_norm);
    return d;
  }

  // temperatures (whole period): pooled residuals of the local linear mean
  for (auto* a : {&d.Txx, &d.Tyy, &d.Tzz, &d.T, &d.Txx_slab, &d.Tyy_slab, &d.Tzz_slab, &d.T_slab})
    a->assign(nz, kNaN);
  for (auto* a : {&d.t_T, &d.t_wz, &d.t_Txx, &d.t_Tyy, &d.t_Tzz}) a->assign(nz * ny, kNaN);
  for (std::size_t k = 0; k < nz; ++k) {
    double rss[3] = {0, 0, 0}, mass = 0;
    for (std::size_t j = 0; j < ny; ++j) {
      const double* s = trans_.data() + (k * ny + j) * kTransFields;
      if (!(s[kTMass] > 0)) continue;
      double r[3];
      cell_residuals(s, r);
      for (int c = 0; c < 3; ++c) rss[c] += r[c];
      mass += s[kTMass];
      d.t_T[k * ny + j] = (r[0] + r[1] + r[2]) / (3.0 * s[kTMass]);
      d.t_Txx[k * ny + j] = r[0] / s[kTMass];
      d.t_Tyy[k * ny + j] = r[1] / s[kTMass];
      d.t_Tzz[k * ny + j] = r[2] / s[kTMass];
      d.t_wz[k * ny + j] = s[kTLz] / s[kTMass];
    }
    if (mass > 0) {
      d.Txx[k] = rss[0] / mass;
      d.Tyy[k] = rss[1] / mass;
      d.Tzz[k] = rss[2] / mass;
      d.T[k] = (rss[0] + rss[1] + rss[2]) / (3.0 * mass);
    }
    double rs[3];
    const double ms = slab_residuals(trans_.data() + k * ny * kTransFields, ny, rs);
    if (ms > 0) {
      d.Txx_slab[k] = rs[0] / ms;
      d.Tyy_slab[k] = rs[1] / ms;
      d.Tzz_slab[k] = rs[2] / ms;
      d.T_slab[k] = (rs[0] + rs[1] + rs[2]) / (3.0 * ms);
    }
  }
  return d;
}

std::vector<StateArray> ProfileSampler::state_arrays() {
  return {{"grid", &grid_},       {"vertical", &vert_}, {"transverse", &trans_},
          {"transverse_blocks", &trans_blk_}, {"outflow", &outflow_}, {"outside", &outside_}};
}

std::vector<StateInt> ProfileSampler::state_counters() {
  return {{"samples", &samples_}, {"begun", &begun_}, {"finished", &finished_},
          {"slabs", &nz_},        {"cells_y", &ny_},  {"blocks", &blocks_},
          {"expected_samples", &expected_}};
}

void ProfileSampler::restored() {
  auto fail = [](const std::string& what) { throw std::runtime_error("sampler restore: " + what); };
  if (blocks_ < 1 || expected_ < 1 || samples_ < 0) fail("bad counters");
  if (!begun()) {
    if (samples_ != 0 || finished()) fail("samples recorded before begin");
    return;
  }
  if (nz_ < 1 || ny_ < 1) fail("bad grid size");
  const auto B = static_cast<std::size_t>(blocks_);
  const auto nz = static_cast<std::size_t>(nz_), ny = static_cast<std::size_t>(ny_);
  if (grid_.size() != 5) fail("grid");
  if (vert_.size() != B * nz * kVertFields) fail("vertical");
  if (trans_.size() != nz * ny * kTransFields) fail("transverse");
  if (trans_blk_.size() != B * nz * ny * kTransBlockFields) fail("transverse_blocks");
  if (outflow_.size() != kOutflowHead + kOutflowPerBlock * B) fail("outflow");
  if (outside_.size() != 3) fail("outside");
  if (grid_[1] != cfg_.dz || grid_[3] != cfg_.W || grid_[4] != cfg_.Lx) fail("grid differs from the configuration");
  double counted = 0;
  for (std::size_t b = 0; b < B; ++b) counted += outflow_[kOutflowHead + kOutflowPerBlock * b + 2];
  if (counted != static_cast<double>(samples_)) fail("sample count differs from the block counts");
  // scratch for the largest grain is sized lazily on the next sample
  zb_.assign(3, 0.0);
  ybound_.assign(3, 0.0);
  ecorner_.assign(9, 0.0);
  contacts_.clear();
  wall_contacts_.clear();
}

}  // namespace chute::measure
