#include "chute/measure/results.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chute/analysis/fits.hpp"
#include "chute/analysis/svg_chart.hpp"
#include "chute/measure/results_json.hpp"

namespace chute::measure {

namespace {

using nlohmann::json;
namespace an = chute::analysis;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool finite(double v) { return std::isfinite(v); }
json num(double v) { return finite(v) ? json(v) : json(nullptr); }

json array_of(const std::vector<double>& a) {
  json j = json::array();
  for (double v : a) j.push_back(num(v));
  return j;
}

// rows [slab][cell] of a [k * ny + j] array
json rows_of(const std::vector<double>& a, std::size_t nz, std::size_t ny) {
  json j = json::array();
  for (std::size_t k = 0; k < nz; ++k) {
    json row = json::array();
    for (std::size_t c = 0; c < ny; ++c) row.push_back(num(a.size() == nz * ny ? a[k * ny + c] : kNaN));
    j.push_back(std::move(row));
  }
  return j;
}

json scalar_json(const an::Scalar& s) {
  json j;
  j["value"] = num(s.value);
  j["uncertainty"] = s.ok() ? num(s.uncertainty) : json(nullptr);
  j["unit"] = s.unit;
  j["blocks"] = s.blocks;
  if (!s.ok()) {
    j["reason"] = s.reason;
  } else if (!finite(s.uncertainty)) {
    j["uncertainty_reason"] = s.uncertainty_reason;
  }
  return j;
}

// a scalar measured directly on each block
an::Scalar from_blocks(double value, const std::vector<double>& per_block, std::string unit,
                       const std::string& missing) {
  an::Scalar s;
  s.unit = std::move(unit);
  if (!finite(value)) {
    s.reason = missing;
    return s;
  }
  s.value = value;
  int good = 0;
  for (double v : per_block) good += finite(v) ? 1 : 0;
  s.blocks = good;
  if (good >= 3) {
    s.uncertainty = an::block_standard_error(per_block);
  } else {
    s.uncertainty_reason = "only " + std::to_string(good) + " blocks with samples";
  }
  return s;
}

// mean nu of the cells whose centres lie more than 2 d from both walls, per slab
std::vector<double> interior_nu(const ProfileData& d, double W) {
  const std::size_t nz = d.z.size(), ny = d.y.size();
  std::vector<double> out;
  if (d.t_nu.size() != nz * ny) return out;
  std::vector<std::size_t> cells;
  for (std::size_t j = 0; j < ny; ++j) {
    if (std::fabs(d.y[j]) < 0.5 * W - 2.0) cells.push_back(j);
  }
  if (cells.empty()) return out;
  out.assign(nz, 0.0);
  for (std::size_t k = 0; k < nz; ++k) {
    for (std::size_t j : cells) out[k] += d.t_nu[k * ny + j];
    out[k] /= static_cast<double>(cells.size());
  }
  return out;
}

// The outermost transverse cells (width dy, against each wall): mass-weighted v_x of the two,
// per slab (every period), and w_z of each (whole period only, empty otherwise).
struct WallCells {
  std::vector<double> vx, mass, wz_left, wz_right;
};
WallCells wall_cells(const ProfileData& d) {
  const std::size_t nz = d.z.size(), ny = d.y.size();
  WallCells w;
  if (ny < 2 || d.t_vx.size() != nz * ny) return w;
  w.vx.assign(nz, kNaN);
  w.mass.assign(nz, 0.0);
  for (std::size_t k = 0; k < nz; ++k) {
    double m = 0, p = 0;
    for (std::size_t j : {std::size_t{0}, ny - 1}) {
      const std::size_t c = k * ny + j;
      if (d.t_mass[c] > 0 && finite(d.t_vx[c])) {
        m += d.t_mass[c];
        p += d.t_mass[c] * d.t_vx[c];
      }
    }
    w.mass[k] = m;
    if (m > 0) w.vx[k] = p / m;
  }
  if (d.t_wz.size() == nz * ny) {
    w.wz_left.resize(nz);
    w.wz_right.resize(nz);
    for (std::size_t k = 0; k < nz; ++k) {
      w.wz_left[k] = d.t_wz[k * ny];
      w.wz_right[k] = d.t_wz[k * ny + ny - 1];
    }
  }
  return w;
}

// mass-weighted mean of v over the slabs with centres in [z_lo, z_hi]
double band_mean(const std::vector<double>& z, const std::vector<double>& v, const std::vector<double>& m,
                 double z_lo, double z_hi) {
  double sm = 0, sv = 0;
  for (std::size_t k = 0; k < z.size() && k < v.size() && k < m.size(); ++k) {
    if (z[k] >= z_lo && z[k] <= z_hi && finite(v[k]) && m[k] > 0) {
      sm += m[k];
      sv += m[k] * v[k];
    }
  }
  return sm > 0 ? sv / sm : kNaN;
}

// transverse nu averaged over the slabs whose centres lie in [z_lo, z_hi] (empty if none)
std::vector<double> band_nu(const ProfileData& d, double z_lo, double z_hi) {
  const std::size_t nz = d.z.size(), ny = d.y.size();
  std::vector<double> out;
  if (d.t_nu.size() != nz * ny) return out;
  int slabs = 0;
  out.assign(ny, 0.0);
  for (std::size_t k = 0; k < nz; ++k) {
    if (!(d.z[k] >= z_lo && d.z[k] <= z_hi)) continue;
    for (std::size_t j = 0; j < ny; ++j) out[j] += d.t_nu[k * ny + j];
    ++slabs;
  }
  if (slabs == 0) return {};
  for (double& v : out) v /= slabs;
  return out;
}

// the fits' inputs, in the order of their fields
an::FlowProfile flow_of(const ProfileData& d, double W) {
  return {d.z, d.nu, d.vx, d.wy, d.Nc, d.mass, d.Nc_wall, interior_nu(d, W), d.phi};
}
an::SidewallProfile side_of(const ProfileData& d) { return {d.y, d.z, d.t_mass, d.t_vx}; }

// standard error per slab of one field over the blocks
std::vector<double> block_error(const std::vector<ProfileData>& blocks,
                                std::vector<double> ProfileData::*field, std::size_t n) {
  std::vector<double> err(n, kNaN), a;
  for (std::size_t k = 0; k < n; ++k) {
    a.clear();
    for (const auto& b : blocks) {
      const auto& v = b.*field;
      if (k < v.size()) a.push_back(v[k]);
    }
    err[k] = an::block_standard_error(a);
  }
  return err;
}

double cosh_curve(double y, double W, const an::CoshFit& f) {
  const double eta = 2.0 * y / W;
  double shape = eta * eta;
  if (finite(f.delta)) {
    const double q = 0.5 * W / f.delta;
    const double s = std::sinh(0.5 * q * eta) / std::sinh(0.5 * q);
    shape = s * s;
  }
  return f.v_c - (f.v_c - f.v_s) * shape;
}

}  // namespace

json profiles_json_value(const ProfileSampler& sampler, const Spec& spec, bool provisional) {
  const double W = spec.geometry.W;
  json out;
  out["provisional"] = provisional || !sampler.finished();
  out["samples"] = sampler.samples();

  const ProfileData d = sampler.profiles(-1);
  std::vector<ProfileData> blocks;
  for (int b = 0; b < sampler.blocks() && d.samples > 0; ++b) {
    ProfileData pb = sampler.profiles(b);
    if (pb.samples > 0) blocks.push_back(std::move(pb));
  }
  std::vector<an::FlowProfile> fb;
  std::vector<an::SidewallProfile> sb;
  for (const auto& b : blocks) {
    fb.push_back(flow_of(b, W));
    sb.push_back(side_of(b));
  }
  const bool have = d.samples > 0;
  const an::FlowScalars fs = have ? an::analyse_flow(flow_of(d, W), fb, side_of(d), sb, W)
                                  : an::analyse_flow({}, {}, {}, {}, W);
  const std::string none = sampler.begun() ? "no samples yet" : "the run did not reach its sampling period";

  // scalars
  json sc;
  std::vector<double> q_b, qi_b;
  for (const auto& b : blocks) {
    q_b.push_back(b.q_star);
    qi_b.push_back(b.q_star_integral);
  }
  const std::string q_missing = have ? "sampling period of zero duration" : none;
  sc["Q_star"] = scalar_json(from_blocks(d.q_star, q_b, "1", q_missing));
  sc["Q_star_integral"] = scalar_json(from_blocks(have ? d.q_star_integral : kNaN, qi_b, "1", none));
  const WallCells wc = have ? wall_cells(d) : WallCells{};
  {
    const std::string why = !have ? none : !fs.tanh.ok ? "volume-fraction fit failed: " + fs.tanh.reason
                                                        : "no grains in the wall cells of the band";
    const double v = fs.tanh.ok ? band_mean(d.z, wc.vx, wc.mass, fs.band_z_lo, fs.band_z_hi) : kNaN;
    std::vector<double> vb, rb;
    for (const auto& b : blocks) {
      const WallCells w = wall_cells(b);
      vb.push_back(fs.tanh.ok ? band_mean(b.z, w.vx, w.mass, fs.band_z_lo, fs.band_z_hi) : kNaN);
    }
    sc["v_s_wall_cells"] = scalar_json(from_blocks(v, vb, "sqrt(gd)", why));
    for (std::size_t i = 0; i < vb.size(); ++i) {
      rb.push_back(fs.V_max.ok() ? vb[i] / fs.V_max.value : kNaN);
    }
    sc["v_s_wall_cells_over_V_max"] =
        scalar_json(from_blocks(fs.V_max.ok() ? v / fs.V_max.value : kNaN, rb, "1",
                                fs.V_max.ok() ? why : (have ? fs.V_max.reason : none)));
  }
  // the sidewall layer of the volume fraction, in the flowing zone and in the creeping zone
  struct Zone {
    const char* name;
    double z_lo, z_hi;
  };
  const double grid_bottom = have && !d.z.empty() ? d.z.front() - 0.5 * sampler.dz() : kNaN;
  const Zone zones[] = {{"flow", fs.tanh.z0 - 0.5 * fs.tanh.l, fs.tanh.z0 + 0.5 * fs.tanh.l},
                        {"creep", grid_bottom + 3.0, fs.tanh.z0 - fs.tanh.l}};
  json nu_bands = json::object();
  for (const Zone& z : zones) {
    an::Scalar r;
    r.unit = "d";
    if (have && fs.tanh.ok) {
      const std::vector<double> nu = band_nu(d, z.z_lo, z.z_hi);
      const an::WallLayer wl = an::fit_wall_layer(d.y, nu, W);
      std::vector<double> per;
      for (const auto& b : blocks) {
        const an::WallLayer w = an::fit_wall_layer(b.y, band_nu(b, z.z_lo, z.z_hi), W);
        per.push_back(w.delta);
      }
      r = from_blocks(wl.delta, per, "d", nu.empty() ? "no slab in the zone" : wl.reason);
      json band;
      band["z_lo"] = z.z_lo;
      band["z_hi"] = z.z_hi;
      band["nu"] = array_of(nu);
      int window = static_cast<int>(std::lround(4.0 / sampler.dy()));
      if (window % 2 == 0) ++window;
      band["nu_smooth"] = array_of(an::savitzky_golay(nu, std::max(window, 5), 3));
      nu_bands[z.name] = band;
    } else {
      r.reason = !have ? none : "volume-fraction fit failed: " + fs.tanh.reason;
    }
    sc[std::string("Delta_nu_") + z.name] = scalar_json(r);
  }
  {
    // rolling on the walls: (w_z,right - w_z,left)/2 x d/2 over v_x; 1 = rolling without sliding
    an::Scalar r;
    r.unit = "1";
    if (have && fs.tanh.ok && !wc.wz_left.empty()) {
      std::vector<double> roll(wc.vx.size(), kNaN);
      for (std::size_t k = 0; k < roll.size(); ++k) roll[k] = 0.25 * (wc.wz_right[k] - wc.wz_left[k]);
      const double base_top = d.z.front() - 0.5 * sampler.dz() + 3.0;
      const double u = band_mean(d.z, roll, wc.mass, base_top, fs.tanh.z0 - fs.tanh.l);
      const double v = band_mean(d.z, wc.vx, wc.mass, base_top, fs.tanh.z0 - fs.tanh.l);
      r.value = u / v;
      if (finite(r.value)) {
        r.uncertainty_reason = "angular velocities across the gap are accumulated over the whole period only";
      } else {
        r.value = kNaN;
        r.reason = "no moving grains in the wall cells of the creeping zone";
      }
    } else {
      r.reason = !have ? none : "volume-fraction fit failed: " + fs.tanh.reason;
    }
    sc["wall_rolling_creep"] = scalar_json(r);
  }
  const std::pair<const char*, const an::Scalar*> named[] = {
      {"nu0", &fs.nu0},
      {"z0", &fs.z0},
      {"l", &fs.l},
      {"h", &fs.h},
      {"V_max", &fs.V_max},
      {"gammadot", &fs.gammadot},
      {"depth_inflection", &fs.depth_inflection},
      {"v_inflection", &fs.v_inflection},
      {"lambda", &fs.lambda},
      {"v_s", &fs.v_s},
      {"v_centre", &fs.v_centre},
      {"Delta_vx", &fs.Delta_vx},
      {"kappa", &fs.kappa},
      {"V_max_scaled", &fs.V_max_scaled},
      {"l_over_W", &fs.l_over_W},
      {"h_over_l", &fs.h_over_l},
      {"Nc_creep", &fs.Nc_creep},
      {"wy_over_half_gammadot", &fs.wy_over_half_gammadot},
      {"V_at_minus_half_l", &fs.V_at_minus_half_l},
      {"nu0_interior", &fs.nu0_interior},
      {"Nc_plateau", &fs.Nc_plateau},
      {"Nc_plateau_with_walls", &fs.Nc_plateau_with_walls},
      {"depth_Nc_half", &fs.depth_Nc_half},
      {"nu_kink", &fs.nu_kink},
      {"Nc_kink", &fs.Nc_kink},
      {"flux_outside_flowing_zone", &fs.flux_outside_flowing_zone},
      {"lambda_equal_weights", &fs.lambda_equal_weights},
      {"v_s_over_V_max", &fs.v_s_over_V_max},
  };
  for (const auto& [name, s] : named) {
    an::Scalar copy = *s;
    if (!have) copy.reason = none;
    sc[name] = scalar_json(copy);
  }
  // T_xx / T_yy over a depth band (temperatures have no block estimate)
  auto t_ratio = [&](const std::vector<double>& txx, const std::vector<double>& tyy, double z_lo, double z_hi,
                     const char* zone) {
    an::Scalar r;
    r.unit = "1";
    if (fs.tanh.ok && have) {
      double sx = 0, sy = 0;
      for (std::size_t k = 0; k < d.z.size(); ++k) {
        if (d.z[k] >= z_lo && d.z[k] <= z_hi && k < txx.size() && finite(txx[k]) && finite(tyy[k])) {
          sx += d.mass[k] * txx[k];
          sy += d.mass[k] * tyy[k];
        }
      }
      if (sy > 0) {
        r.value = sx / sy;
        r.uncertainty_reason = "temperatures are accumulated over the whole sampling period only";
      } else {
        r.reason = std::string("no temperature in the ") + zone;
      }
    } else {
      r.reason = have ? "volume-fraction fit failed: " + fs.tanh.reason : none;
    }
    return scalar_json(r);
  };
  {
    const double z0 = fs.tanh.z0, l = fs.tanh.l, base_top = d.z.empty() ? kNaN : d.z.front() - 0.5 * sampler.dz() + 3.0;
    sc["Txx_over_Tyy_flow"] = t_ratio(d.Txx, d.Tyy, fs.band_z_lo, fs.band_z_hi, "flowing zone");
    sc["Txx_over_Tyy_flow_slab"] = t_ratio(d.Txx_slab, d.Tyy_slab, z0 - 0.5 * l, z0 + 0.5 * l, "flowing zone");
    sc["Txx_over_Tyy_creep_slab"] = t_ratio(d.Txx_slab, d.Tyy_slab, base_top, z0 - l, "creeping zone");
    sc["Txx_over_Tyy_surface_slab"] = t_ratio(d.Txx_slab, d.Tyy_slab, z0 + 0.5 * l, z0 + l, "dilute zone");
    // T_xx ~ gamma-dot^chi (fig. 15) from 3 d above the floor to the top of the flowing zone
    // (z0 + l/2): the whole curve but the gaseous zone, the paper's ~1.5
    an::Scalar chi;
    chi.unit = "1";
    if (fs.tanh.ok && have) {
      chi = an::fit_temperature_exponent(d.z, d.vx, d.Txx_slab, base_top, z0 + 0.5 * l);
    } else {
      chi.reason = have ? "volume-fraction fit failed: " + fs.tanh.reason : none;
    }
    sc["chi_Txx_gammadot"] = scalar_json(chi);
  }
  {
    json rg;
    rg["criterion"] = "II when l/W >= 1, else I";
    rg["unit"] = "";
    if (!fs.regime.empty() && have) {
      rg["value"] = fs.regime;
    } else {
      rg["value"] = nullptr;
      rg["reason"] = have ? fs.regime_reason : none;
    }
    sc["regime"] = rg;
  }
  out["scalars"] = sc;

  if (!have) {
    out["profiles"] = nullptr;
    out["transverse"] = nullptr;
    return out;
  }

  // vertical profiles
  const std::size_t nz = d.z.size(), ny = d.y.size();
  json pr;
  pr["samples"] = d.samples;
  pr["duration"] = d.duration;
  pr["dz"] = sampler.dz();
  pr["z_lo"] = sampler.z_lo();
  pr["outside_fraction"] = d.outside_fraction;
  pr["z"] = array_of(d.z);
  std::vector<double> depth(nz, kNaN);
  if (fs.tanh.ok) {
    for (std::size_t k = 0; k < nz; ++k) depth[k] = fs.tanh.z0 - d.z[k];
    pr["depth"] = array_of(depth);
  } else {
    pr["depth"] = nullptr;
    pr["depth_reason"] = "volume-fraction fit failed: " + fs.tanh.reason;
  }
  const std::pair<const char*, std::vector<double> ProfileData::*> with_err[] = {
      {"nu", &ProfileData::nu}, {"vx", &ProfileData::vx}, {"vy", &ProfileData::vy},
      {"vz", &ProfileData::vz}, {"wx", &ProfileData::wx}, {"wy", &ProfileData::wy},
      {"wz", &ProfileData::wz}, {"Nc", &ProfileData::Nc}, {"Nc_wall", &ProfileData::Nc_wall},
      {"phi", &ProfileData::phi}};
  for (const auto& [name, field] : with_err) {
    pr[name] = array_of(d.*field);
    pr[std::string(name) + "_err"] = array_of(block_error(blocks, field, nz));
  }
  pr["Txx"] = array_of(d.Txx);
  pr["Tyy"] = array_of(d.Tyy);
  pr["Tzz"] = array_of(d.Tzz);
  pr["T"] = array_of(d.T);
  pr["Txx_slab"] = array_of(d.Txx_slab);
  pr["Tyy_slab"] = array_of(d.Tyy_slab);
  pr["Tzz_slab"] = array_of(d.Tzz_slab);
  pr["T_slab"] = array_of(d.T_slab);
  std::vector<double> shear(nz, kNaN);
  for (std::size_t k = 1; k + 1 < nz; ++k) shear[k] = (d.vx[k + 1] - d.vx[k - 1]) / (2.0 * sampler.dz());
  pr["shear_rate"] = array_of(shear);
  // the grains against the walls: the outermost transverse cells
  {
    std::vector<double> err(nz, kNaN), a;
    std::vector<WallCells> wb;
    for (const auto& b : blocks) wb.push_back(wall_cells(b));
    for (std::size_t k = 0; k < nz; ++k) {
      a.clear();
      for (const auto& w : wb) a.push_back(k < w.vx.size() ? w.vx[k] : kNaN);
      err[k] = an::block_standard_error(a);
    }
    pr["vx_wall"] = array_of(wc.vx);
    pr["vx_wall_err"] = array_of(err);
    pr["wz_wall_left"] = array_of(wc.wz_left);
    pr["wz_wall_right"] = array_of(wc.wz_right);
    std::vector<double> roll(nz, kNaN);
    for (std::size_t k = 0; k < nz && !wc.wz_left.empty(); ++k)
      roll[k] = 0.25 * (wc.wz_right[k] - wc.wz_left[k]) / wc.vx[k];
    pr["wall_rolling"] = array_of(roll);
  }
  // fit curves
  if (fs.tanh.ok) {
    std::vector<double> c(nz);
    for (std::size_t k = 0; k < nz; ++k)
      c[k] = 0.5 * fs.tanh.nu0 * (1.0 + std::tanh(2.0 * (fs.tanh.z0 - d.z[k]) / fs.tanh.l));
    pr["nu_fit"] = array_of(c);
  } else {
    pr["nu_fit"] = nullptr;
  }
  if (fs.shear.ok && fs.V_max.ok()) {
    std::vector<double> c(nz, kNaN);
    for (std::size_t k = 0; k < nz; ++k) {
      const double v = fs.shear.v_i + fs.shear.gammadot * (d.z[k] - fs.shear.z_i);
      if (v >= 0 && v <= fs.V_max.value) c[k] = v;
    }
    pr["vx_tangent"] = array_of(c);
  } else {
    pr["vx_tangent"] = nullptr;
  }
  if (fs.creep.ok) {
    std::vector<double> c(nz, kNaN);
    for (std::size_t k = 0; k < nz; ++k) {
      if (d.z[k] >= fs.creep.z_bottom - 1e-9 && d.z[k] <= fs.creep.z_top + 1e-9)
        c[k] = std::exp(fs.creep.ln_v_ref + (d.z[k] - fs.creep.z_ref) / fs.creep.lambda);
    }
    pr["vx_creep_fit"] = array_of(c);
  } else {
    pr["vx_creep_fit"] = nullptr;
  }
  out["profiles"] = pr;

  // transverse
  json tr;
  tr["dy"] = sampler.dy();
  tr["dz"] = sampler.dz();
  tr["y"] = array_of(d.y);
  tr["z"] = array_of(d.z);
  tr["depth"] = fs.tanh.ok ? array_of(depth) : json(nullptr);
  tr["nu"] = rows_of(d.t_nu, nz, ny);
  tr["vx"] = rows_of(d.t_vx, nz, ny);
  tr["T"] = rows_of(d.t_T, nz, ny);
  tr["wz"] = rows_of(d.t_wz, nz, ny);
  tr["nu_bands"] = nu_bands;
  tr["Txx"] = rows_of(d.t_Txx, nz, ny);
  tr["Tyy"] = rows_of(d.t_Tyy, nz, ny);
  tr["Tzz"] = rows_of(d.t_Tzz, nz, ny);
  if (fs.tanh.ok) {
    json band;
    band["z_lo"] = fs.band_z_lo;
    band["z_hi"] = fs.band_z_hi;
    band["depth_lo"] = fs.tanh.z0 - fs.band_z_hi;
    band["depth_hi"] = fs.tanh.z0 - fs.band_z_lo;
    band["y"] = array_of(fs.band_y);
    band["vx"] = array_of(fs.band_vx);
    if (fs.cosh.ok) {
      std::vector<double> c(fs.band_y.size());
      for (std::size_t j = 0; j < c.size(); ++j) c[j] = cosh_curve(fs.band_y[j], W, fs.cosh);
      band["vx_fit"] = array_of(c);
      // the fitted curve from wall to wall
      std::vector<double> cy(41), cv(41);
      for (std::size_t i = 0; i < cy.size(); ++i) {
        cy[i] = -0.5 * W + W * static_cast<double>(i) / 40.0;
        cv[i] = cosh_curve(cy[i], W, fs.cosh);
      }
      band["curve_y"] = array_of(cy);
      band["curve_vx"] = array_of(cv);
    } else {
      band["vx_fit"] = nullptr;
      band["curve_y"] = nullptr;
      band["curve_vx"] = nullptr;
    }
    tr["band"] = band;
  } else {
    tr["band"] = nullptr;
  }
  out["transverse"] = tr;
  return out;
}

std::string profiles_json(const ProfileSampler& sampler, const Spec& spec, bool provisional) {
  return profiles_json_value(sampler, spec, provisional).dump(1);
}

// ---------------------------------------------------------------------------
// exports

namespace {

json parse_result(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ResultsError(ResultsError::Kind::document, std::string("result is not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("profiles")) throw ResultsError(ResultsError::Kind::document, "result has no 'profiles' (not a chute result?)");
  if (j["profiles"].is_null()) {
    std::string why = "the run recorded no profiles";
    if (j.contains("scalars") && j["scalars"].contains("nu0") && j["scalars"]["nu0"].contains("reason"))
      why += ": " + j["scalars"]["nu0"]["reason"].get<std::string>();
    throw ResultsError(ResultsError::Kind::document, why);
  }
  return j;
}

void ensure_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) throw ResultsError(ResultsError::Kind::io, "cannot create directory " + dir);
}

// An export's input: the result document, checked, and the folder it writes into, created.
json export_input(const std::string& result_json_text, const std::string& dir) {
  json j = parse_result(result_json_text);
  ensure_dir(dir);
  return j;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw ResultsError(ResultsError::Kind::io, "cannot write " + path);
}

std::string cell(const json& v) {
  if (!v.is_number()) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v.get<double>());
  return buf;
}

std::string csv_quote(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// the per-slab columns of profiles: z, depth, then the others in key order
std::vector<std::string> profile_columns(const json& pr) {
  const std::size_t n = pr["z"].size();
  std::vector<std::string> cols = {"z", "depth"};
  for (const auto& [key, value] : pr.items()) {
    if (key == "z" || key == "depth") continue;
    if (value.is_array() && value.size() == n) cols.push_back(key);
  }
  return cols;
}

std::vector<double> numbers(const json& a) {
  std::vector<double> v;
  if (!a.is_array()) return v;
  for (const auto& x : a) v.push_back(x.is_number() ? x.get<double>() : kNaN);
  return v;
}

}  // namespace

std::vector<std::string> write_profiles_csv(const std::string& result_json_text, const std::string& dir) {
  const json j = export_input(result_json_text, dir);
  std::vector<std::string> written;
  const json& pr = j["profiles"];
  const std::size_t nz = pr["z"].size();
  {
    const auto cols = profile_columns(pr);
    std::ostringstream s;
    for (std::size_t c = 0; c < cols.size(); ++c) s << (c ? "," : "") << cols[c];
    s << "\n";
    for (std::size_t k = 0; k < nz; ++k) {
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const json& col = pr[cols[c]];
        s << (c ? "," : "") << (col.is_array() ? cell(col[k]) : std::string());
      }
      s << "\n";
    }
    const std::string path = (std::filesystem::path(dir) / "profiles.csv").string();
    write_text(path, s.str());
    written.push_back(path);
  }
  if (j.contains("transverse") && j["transverse"].is_object()) {
    const json& tr = j["transverse"];
    const std::size_t ny = tr["y"].size();
    const char* fields[] = {"nu", "vx", "T", "wz", "Txx", "Tyy", "Tzz"};
    std::ostringstream s;
    s << "y,z,depth";
    for (const char* f : fields) s << "," << f;
    s << "\n";
    for (std::size_t k = 0; k < tr["z"].size(); ++k) {
      for (std::size_t c = 0; c < ny; ++c) {
        s << cell(tr["y"][c]) << "," << cell(tr["z"][k]) << ","
          << (tr["depth"].is_array() ? cell(tr["depth"][k]) : std::string());
        for (const char* f : fields) {  // a result written before a field existed lacks it
          const bool has = tr.contains(f) && tr[f].is_array() && k < tr[f].size() && tr[f][k].is_array() &&
                           c < tr[f][k].size();
          s << "," << (has ? cell(tr[f][k][c]) : std::string());
        }
        s << "\n";
      }
    }
    const std::string path = (std::filesystem::path(dir) / "transverse.csv").string();
    write_text(path, s.str());
    written.push_back(path);
  }
  if (j.contains("scalars") && j["scalars"].is_object()) {
    std::ostringstream s;
    s << "name,value,uncertainty,unit,blocks,reason\n";
    for (const auto& [name, v] : j["scalars"].items()) {
      std::string value = v.contains("value") && v["value"].is_string() ? v["value"].get<std::string>()
                                                                        : cell(v.value("value", json()));
      std::string reason = v.value("reason", v.value("uncertainty_reason", std::string()));
      s << name << "," << value << "," << cell(v.value("uncertainty", json())) << ","
        << csv_quote(v.value("unit", std::string())) << "," << cell(v.value("blocks", json())) << ","
        << csv_quote(reason) << "\n";
    }
    const std::string path = (std::filesystem::path(dir) / "scalars.csv").string();
    write_text(path, s.str());
    written.push_back(path);
  }
  return written;
}

// ---------------------------------------------------------------------------
// SVG plots

namespace {

constexpr double kPlotMinNu = 0.005;

struct Series {
  std::vector<double> x, y;  // NaN breaks the line
  std::string colour;
  bool dashed = false;
  bool dots = false;
};

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// about five round tick values covering [lo, hi]
std::vector<double> ticks(double lo, double hi) {
  std::vector<double> t;
  const double span = hi - lo;
  if (!(span > 0)) return {lo};
  const double step = svg::round_step(span / 5.0);
  const double first = std::ceil(lo / step);
  for (int i = 0; i <= 20; ++i) {
    const double v = (first + i) * step;
    if (v > hi + 1e-9 * span) break;
    t.push_back(std::fabs(v) < 1e-9 * step ? 0.0 : v);
  }
  return t;
}

// One panel: x horizontal (value), y vertical (depth, increasing downward if flip).
std::string panel(double px, double py, double w, double h, const std::string& xlabel,
                  const std::string& ylabel, const std::vector<Series>& series, bool flip_y) {
  double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!finite(s.x[i]) || !finite(s.y[i])) continue;
      xlo = std::min(xlo, s.x[i]);
      xhi = std::max(xhi, s.x[i]);
      ylo = std::min(ylo, s.y[i]);
      yhi = std::max(yhi, s.y[i]);
    }
  }
  std::ostringstream o;
  o << "<g>\n<rect x='" << px << "' y='" << py << "' width='" << w << "' height='" << h
    << "' fill='none' stroke='#333'/>\n";
  o << "<text x='" << px + 0.5 * w << "' y='" << py + h + 34 << "' text-anchor='middle'>" << xlabel << "</text>\n";
  o << "<text x='" << px - 40 << "' y='" << py + 0.5 * h << "' text-anchor='middle' transform='rotate(-90 "
    << px - 40 << " " << py + 0.5 * h << ")'>" << ylabel << "</text>\n";
  if (!(xhi >= xlo) || !(yhi >= ylo)) {
    o << "<text x='" << px + 0.5 * w << "' y='" << py + 0.5 * h << "' text-anchor='middle'>no data</text>\n</g>\n";
    return o.str();
  }
  // a range too narrow to resolve (a constant profile) is widened around its value
  auto widen = [](double& lo, double& hi) {
    const double scale = std::max({std::fabs(lo), std::fabs(hi), 1e-300});
    if (hi - lo <= 1e-9 * scale) {
      const double mid = 0.5 * (lo + hi), half = std::max(0.5 * std::fabs(mid), 1e-12);
      lo = mid - half;
      hi = mid + half;
    }
  };
  widen(xlo, xhi);
  widen(ylo, yhi);
  const double padx = 0.04 * (xhi - xlo);
  xlo -= padx;
  xhi += padx;
  auto X = [&](double v) { return px + (v - xlo) / (xhi - xlo) * w; };
  auto Y = [&](double v) { return flip_y ? py + (v - ylo) / (yhi - ylo) * h : py + h - (v - ylo) / (yhi - ylo) * h; };
  for (double t : ticks(xlo, xhi)) {
    o << "<line x1='" << X(t) << "' y1='" << py + h << "' x2='" << X(t) << "' y2='" << py + h + 5 << "' stroke='#333'/>"
      << "<text x='" << X(t) << "' y='" << py + h + 18 << "' text-anchor='middle' font-size='11'>" << fmt(t) << "</text>\n";
  }
  for (double t : ticks(ylo, yhi)) {
    o << "<line x1='" << px - 5 << "' y1='" << Y(t) << "' x2='" << px << "' y2='" << Y(t) << "' stroke='#333'/>"
      << "<text x='" << px - 8 << "' y='" << Y(t) + 4 << "' text-anchor='end' font-size='11'>" << fmt(t) << "</text>\n";
  }
  for (const auto& s : series) {
    if (s.dots) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (finite(s.x[i]) && finite(s.y[i]))
          o << "<circle cx='" << X(s.x[i]) << "' cy='" << Y(s.y[i]) << "' r='2.5' fill='" << s.colour << "'/>\n";
      }
      continue;
    }
    std::string path;
    bool pen = false;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!finite(s.x[i]) || !finite(s.y[i])) {
        pen = false;
        continue;
      }
      path += (pen ? " L" : " M") + fmt(X(s.x[i])) + " " + fmt(Y(s.y[i]));
      pen = true;
    }
    if (!path.empty()) {
      o << "<path d='" << path << "' fill='none' stroke='" << s.colour << "' stroke-width='1.5'"
        << (s.dashed ? " stroke-dasharray='6 4'" : "") << "/>\n";
    }
  }
  o << "</g>\n";
  return o.str();
}

std::string svg_document(double w, double h, const std::string& title, const std::string& body) {
  std::ostringstream o;
  o << "<?xml version='1.0' encoding='UTF-8'?>\n<svg xmlns='http://www.w3.org/2000/svg' width='" << w
    << "' height='" << h << "' viewBox='0 0 " << w << " " << h
    << "' font-family='sans-serif' font-size='13'>\n<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='" << 0.5 * w << "' y='22' text-anchor='middle' font-size='15'>" << title << "</text>\n"
    << body << "</svg>\n";
  return o.str();
}


}  // namespace

std::vector<std::string> write_profile_plots(const std::string& result_json_text, const std::string& dir) {
  const json j = export_input(result_json_text, dir);
  std::vector<std::string> written;
  const json& pr = j["profiles"];
  const bool have_depth = pr["depth"].is_array();
  // slabs so dilute that a few grain passages make their averages are left out of the plot
  std::vector<double> y = numbers(have_depth ? pr["depth"] : pr["z"]);
  const std::vector<double> nu = numbers(pr["nu"]);
  for (std::size_t k = 0; k < y.size(); ++k) {
    if (!(k < nu.size() && nu[k] >= kPlotMinNu)) y[k] = kNaN;
  }
  const std::string ylabel = have_depth ? "depth z0 - z [d]" : "height z [d]";
  std::string title = "chute";
  if (j.contains("spec") && j["spec"].is_object()) {
    const json& sp = j["spec"];
    title = sp.value("name", std::string("chute"));
    if (sp.contains("geometry") && sp.contains("protocol")) {
      title += "   W = " + fmt(sp["geometry"].value("W", kNaN)) + " d,  theta = " +
               fmt(sp["protocol"].value("theta", kNaN)) + " deg";
    }
  }
  if (j.value("provisional", false)) title += "   (provisional)";
  title = svg::xml_escape(title);

  const std::vector<double> vx = numbers(pr["vx"]);
  std::vector<double> log_vx(vx.size(), kNaN), log_fit(vx.size(), kNaN);
  const std::vector<double> creep = numbers(pr["vx_creep_fit"]);
  for (std::size_t k = 0; k < vx.size(); ++k) {
    if (vx[k] > 0) log_vx[k] = std::log10(vx[k]);
    if (k < creep.size() && creep[k] > 0) log_fit[k] = std::log10(creep[k]);
  }
  const double w = 230, h = 420, top = 50, left = 70, gap = 85;
  std::string body;
  body += panel(left, top, w, h, "volume fraction nu", ylabel,
                {{nu, y, "#1f5fa8"}, {numbers(pr["nu_fit"]), y, "#000", true}}, have_depth);
  body += panel(left + (w + gap), top, w, h, "v_x [sqrt(gd)]", ylabel,
                {{vx, y, "#b8401a"}, {numbers(pr["vx_tangent"]), y, "#000", true}}, have_depth);
  body += panel(left + 2 * (w + gap), top, w, h, "T, T_xx, T_yy [gd]", ylabel,
                {{numbers(pr["T"]), y, "#2a7a2a"}, {numbers(pr["Txx"]), y, "#8a5ac8", true},
                 {numbers(pr["Tyy"]), y, "#c89a2a", true}},
                have_depth);
  body += panel(left + 3 * (w + gap), top, w, h, "log10 v_x (creeping zone)", ylabel,
                {{log_vx, y, "#b8401a"}, {log_fit, y, "#000", true}}, have_depth);
  body += "<text x='" + fmt(left) + "' y='" + fmt(top + h + 62) +
          "' font-size='11'>dashed: tanh fit of nu; tangent at the inflection point; T_xx (purple), T_yy "
          "(ochre); exponential creep fit. Slabs with nu &lt; " + fmt(kPlotMinNu) + " are not drawn.</text>\n";
  const std::string p1 = (std::filesystem::path(dir) / "profiles.svg").string();
  write_text(p1, svg_document(left + 4 * (w + gap), top + h + 80, title, body));
  written.push_back(p1);

  if (j.contains("transverse") && j["transverse"].is_object() && j["transverse"]["band"].is_object()) {
    const json& band = j["transverse"]["band"];
    const std::vector<double> by = numbers(band["y"]);
    std::string tb = panel(left, top, 420, 300, "y [d]", "v_x [sqrt(gd)]",
                           {{by, numbers(band["vx"]), "#b8401a", false, true},
                            {numbers(band["curve_y"]), numbers(band["curve_vx"]), "#000", true}},
                           false);
    tb += "<text x='" + fmt(left) + "' y='" + fmt(top + 300 + 56) + "' font-size='11'>v_x averaged over depths " +
          fmt(band.value("depth_lo", kNaN)) + " .. " + fmt(band.value("depth_hi", kNaN)) +
          " d; dashed: cosh fit</text>\n";
    const std::string p2 = (std::filesystem::path(dir) / "transverse.svg").string();
    write_text(p2, svg_document(left + 470, top + 300 + 76, title, tb));
    written.push_back(p2);
  }
  return written;
}

}  // namespace chute::measure
