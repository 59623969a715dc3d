// chute_speed_accuracy: microscopic accuracy of the engine against the time step.
//
// For dt/t_c from 0.005 to 0.6 (and one point beyond the velocity-Verlet limit) and for
// the smallest (R = 0.4) and largest (R = 0.6) grains, it measures
//   - e_n and the contact duration of a head-on grain-grain and a grain-sidewall collision,
//   - the final speed of a sphere sliding on a sidewall (5/7 v0) and its rolling condition,
// each over several random contact phases (initial gap drawn within one step of travel),
// and writes microscopic.csv and microscopic.svg (error against steps per contact).
//
// Usage: chute_speed_accuracy [OUTPUT_DIR]   (default docs/speed-accuracy)
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "chute/analysis/svg_chart.hpp"
#include "chute/engine/free_space.hpp"
#include "chute/engine/material.hpp"
#include "chute/engine/particles.hpp"
#include "chute/engine/simulation.hpp"

namespace fs = std::filesystem;
using namespace chute;

namespace {

// The errors depend on dt/t_c only; k_n sets the time unit of the contact.
constexpr double kKn = 1e5;
constexpr double kEn = 0.88;
constexpr double kMu = 0.5;
constexpr double kHalfW = 5.0;
constexpr int kPhases = 48;      // collision phases per point
constexpr int kRollPhases = 4;   // rolling runs per point (each about 1.7 time units)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

EngineParams free_space(double dt) { return chute::free_space(Material{kKn, 2.0 / 7.0, kEn, kMu, kMu}, dt); }

EngineParams with_walls(double dt) {
  EngineParams p = free_space(dt);
  p.box.walls = true;
  p.box.half_w = kHalfW;
  return p;
}

struct Collision {
  double restitution = kNaN;
  double duration = kNaN;
};

// Steps a two-body or body-wall approach at unit normal speed until the gap opens again;
// crossing times are interpolated linearly between the steps that straddle them.
template <class Gap, class Rebound>
Collision collide(Simulation& sim, Gap gap, Rebound rebound) {
  const double dt = sim.params().dt;
  double t_in = -1, t_out = -1;
  for (int s = 0; s < 2000000 && t_out < 0; ++s) {
    const double g0 = gap(), t0 = sim.time();
    sim.step();
    const double g1 = gap();
    if (!std::isfinite(g1)) return {};
    if (g0 > 0 && g1 <= 0) t_in = t0 + dt * g0 / (g0 - g1);
    if (g0 <= 0 && g1 > 0) t_out = t0 + dt * g0 / (g0 - g1);
  }
  if (t_in < 0 || t_out < 0) return {};
  return {rebound(), t_out - t_in};
}

Collision grain_grain(double r, double dt_over_tc, double phase) {
  const double dt = dt_over_tc * contact_duration(kKn, 0.5 * grain_mass(r), kEn);
  const double gap0 = 0.01 + phase * dt;  // relative speed 1
  Particles p;
  p.add(-r - 0.5 * gap0, 0, 0, r, false);
  p.add(r + 0.5 * gap0, 0, 0, r, false);
  p.vx[0] = 0.5;
  p.vx[1] = -0.5;
  Simulation sim(p, free_space(dt));
  const Particles& q = sim.particles();
  return collide(sim, [&] { return q.x[1] - q.x[0] - 2 * r; }, [&] { return q.vx[1] - q.vx[0]; });
}

Collision grain_wall(double r, double dt_over_tc, double phase) {
  const double dt = dt_over_tc * contact_duration(kKn, grain_mass(r), kEn);
  const double gap0 = 0.01 + phase * dt;  // normal speed 1
  Particles p;
  p.add(0, -kHalfW + r + gap0, 0, r, false);
  p.vy[0] = -1.0;
  Simulation sim(p, with_walls(dt));
  const Particles& q = sim.particles();
  return collide(sim, [&] { return q.y[0] + kHalfW - r; }, [&] { return q.vy[0]; });
}

struct Rolling {
  double v = kNaN;       ///< mean final speed along x
  double wr = kNaN;      ///< mean w_z R
  bool stable = true;
  std::uint64_t fail_step = 0;
  double fail_overlap = kNaN;  ///< overlap / resting overlap when the run was stopped
};

// A grain resting on the sidewall y = -W/2 under gravity -y starts sliding at v0 = 1 along x.
// Slip ends at t = 2 v0 / (7 mu g) = 0.57; the mean is taken over 0.5 time units after
// t = 1.2, starting at a random offset within one tangential period (about 2 t_c), because
// gamma_t = 0 leaves the tangential spring oscillating.
Rolling rolling(double r, double dt_over_tc, double phase) {
  const double m = grain_mass(r);
  const double tc = contact_duration(kKn, m, kEn);
  const double dt = dt_over_tc * tc;
  const double rest = m / kKn;
  Particles p;
  p.add(0, -kHalfW + r - rest, 0, r, false);
  p.vx[0] = 1.0;
  EngineParams ep = with_walls(dt);
  ep.gravity = {0, -1, 0};
  Simulation sim(p, ep);
  const Particles& q = sim.particles();
  Rolling out;
  auto broken = [&] {
    const double overlap = r - (q.y[0] + kHalfW);
    if (std::isfinite(overlap) && std::isfinite(q.vx[0]) && std::fabs(overlap) < 100 * rest) return false;
    out.stable = false;
    out.fail_step = sim.step_count();
    out.fail_overlap = overlap / rest;
    return true;
  };
  const auto settle = static_cast<std::uint64_t>(1.2 / dt + phase * 2.0 * tc / dt);
  for (std::uint64_t s = 0; s < settle; ++s) {
    sim.step();
    if (broken()) return out;
  }
  const auto n = static_cast<std::uint64_t>(0.5 / dt);
  double v = 0, wr = 0;
  for (std::uint64_t s = 0; s < n; ++s) {
    sim.step();
    if (broken()) return out;
    v += q.vx[0];
    wr += q.wz[0] * r;
  }
  out.v = v / static_cast<double>(n);
  out.wr = wr / static_cast<double>(n);
  return out;
}

struct Row {
  Row(std::string q, double r, double dtc) : quantity(std::move(q)), radius(r), dt_over_tc(dtc) {}
  std::string quantity;
  double radius;
  double dt_over_tc;
  double mean = kNaN, max = kNaN, signed_mean = kNaN;
  int samples = 0;
  bool stable = true;
  std::string note;
};

// Mean and max of |err| and the signed mean over the phases; any non-finite sample
// marks the point unstable.
Row summarise(std::string quantity, double r, double dtc, const std::vector<double>& err) {
  Row row(std::move(quantity), r, dtc);
  row.samples = static_cast<int>(err.size());
  double sum = 0, abs_sum = 0, worst = 0;
  for (double e : err) {
    if (!std::isfinite(e)) {
      row.stable = false;
      row.note = "non-finite";
      return row;
    }
    sum += e;
    abs_sum += std::fabs(e);
    worst = std::max(worst, std::fabs(e));
  }
  const double n = static_cast<double>(err.size());
  row.mean = abs_sum / n;
  row.max = worst;
  row.signed_mean = sum / n;
  return row;
}

std::vector<Row> measure(double r, double dtc, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  // stratified phases: one uniform draw in each of kPhases equal slices of a step
  auto phase = [&](int k, int n) { return (k + uni(rng)) / n; };
  const double tc_gg = contact_duration(kKn, 0.5 * grain_mass(r), kEn);
  const double tc_gw = contact_duration(kKn, grain_mass(r), kEn);
  std::vector<double> en_gg, en_gw, tc_gg_err, tc_gw_err, roll_v, roll_wr;
  for (int k = 0; k < kPhases; ++k) {
    const Collision gg = grain_grain(r, dtc, phase(k, kPhases));
    en_gg.push_back(gg.restitution / kEn - 1.0);
    tc_gg_err.push_back(gg.duration / tc_gg - 1.0);
    const Collision gw = grain_wall(r, dtc, phase(k, kPhases));
    en_gw.push_back(gw.restitution / kEn - 1.0);
    tc_gw_err.push_back(gw.duration / tc_gw - 1.0);
  }
  Rolling unstable;
  bool roll_ok = true;
  for (int k = 0; k < kRollPhases && roll_ok; ++k) {
    const Rolling ro = rolling(r, dtc, phase(k, kRollPhases));
    if (!ro.stable) {
      roll_ok = false;
      unstable = ro;
      continue;
    }
    roll_v.push_back(ro.v / (5.0 / 7.0) - 1.0);
    roll_wr.push_back((-ro.wr - ro.v) / ro.v);
  }
  std::vector<Row> rows;
  // a rebound faster than the approach means the collision created energy
  for (const auto* en : {&en_gg, &en_gw}) {
    Row row = summarise(en == &en_gg ? "en_grain_grain" : "en_grain_wall", r, dtc, *en);
    const auto gained = std::count_if(en->begin(), en->end(), [](double e) { return (1 + e) * kEn > 1.0; });
    if (gained > 0) row.note = "energy gained (e > 1) in " + std::to_string(gained) + " of " + std::to_string(en->size()) + " phases";
    rows.push_back(row);
  }
  rows.push_back(summarise("tc_grain_grain", r, dtc, tc_gg_err));
  rows.push_back(summarise("tc_grain_wall", r, dtc, tc_gw_err));
  if (roll_ok) {
    rows.push_back(summarise("rolling_v", r, dtc, roll_v));
    rows.push_back(summarise("rolling_wR", r, dtc, roll_wr));
  } else {
    std::ostringstream note;
    note << "resting contact diverged: overlap " << unstable.fail_overlap << " x m g/k_n at step "
         << unstable.fail_step;
    for (const char* q : {"rolling_v", "rolling_wR"}) {
      Row row(q, r, dtc);
      row.samples = 1;
      row.stable = false;
      row.note = note.str();
      rows.push_back(row);
    }
  }
  return rows;
}

// ---- SVG chart -------------------------------------------------------------

struct Series {
  std::string key, label, colour;
};

// chart layout [px]
constexpr double kLeft = 90, kTop = 50, kPlotW = 620, kPlotH = 440;
constexpr double kWidth = 960, kHeight = 580;

using svg::fmt;

void write_svg(const fs::path& file, const std::vector<Row>& rows, const std::vector<double>& dts,
               double limit) {
  const std::vector<Series> series = {
      {"en_grain_grain", "e_n, grain-grain", "#1f77b4"},
      {"en_grain_wall", "e_n, grain-wall", "#6baed6"},
      {"tc_grain_grain", "contact duration, grain-grain", "#d62728"},
      {"tc_grain_wall", "contact duration, grain-wall", "#ff9896"},
      {"rolling_v", "rolling speed vs 5/7 v0", "#2ca02c"},
      {"rolling_wR", "rolling condition wR vs v", "#98df8a"},
  };
  const double floor_err = 1e-7;
  // worst of the two radii, per quantity and dt/t_c, of the phase mean (or max) of |error|
  auto value = [&](const std::string& key, double dtc, bool use_max) {
    double v = -1;
    for (const Row& r : rows) {
      if (r.quantity == key && r.dt_over_tc == dtc && r.stable) v = std::max(v, use_max ? r.max : r.mean);
    }
    return v < 0 ? v : std::max(v, floor_err);
  };
  double ymax = floor_err;
  for (const Series& s : series) {
    for (double d : dts) ymax = std::max(ymax, value(s.key, d, true));
  }
  const double y1 = std::pow(10.0, std::ceil(std::log10(ymax)));
  const double y0 = floor_err;
  const svg::Axis cx{1.0, 300.0, true, kLeft, kLeft + kPlotW};
  const svg::Axis cy{y0, y1, true, kTop + kPlotH, kTop};
  std::ofstream o(file);
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" font-family=\"sans-serif\" font-size=\"13\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  const double L = kLeft, T = kTop, W = kPlotW, H = kPlotH;
  o << "<text x=\"" << L + W / 2 << "\" y=\"28\" text-anchor=\"middle\" font-size=\"15\">"
    << "Microscopic accuracy of velocity Verlet (k_n = 1e5, e_n = 0.88, mu = 0.5, R = 0.4 and 0.6)</text>\n";
  // decade grid and tick labels
  for (int e = 0; std::pow(10.0, e) <= 300.0; ++e) {
    for (int m = 1; m < 10; ++m) {
      const double x = m * std::pow(10.0, e);
      if (x > 300.0) break;
      o << "<line x1=\"" << cx.map(x) << "\" y1=\"" << T << "\" x2=\"" << cx.map(x) << "\" y2=\"" << T + H
        << "\" stroke=\"" << (m == 1 ? "#bbb" : "#eee") << "\"/>\n";
    }
    o << "<text x=\"" << cx.map(std::pow(10.0, e)) << "\" y=\"" << T + H + 18 << "\" text-anchor=\"middle\">"
      << fmt(std::pow(10.0, e)) << "</text>\n";
  }
  for (int e = static_cast<int>(std::lround(std::log10(y0))); e <= std::lround(std::log10(y1)); ++e) {
    const double y = std::pow(10.0, e);
    o << "<line x1=\"" << L << "\" y1=\"" << cy.map(y) << "\" x2=\"" << L + W << "\" y2=\"" << cy.map(y)
      << "\" stroke=\"#bbb\"/>\n";
    o << "<text x=\"" << L - 8 << "\" y=\"" << cy.map(y) + 4 << "\" text-anchor=\"end\">10<tspan dy=\"-6\" font-size=\"10\">"
      << e << "</tspan></text>\n";
  }
  // 1% and 0.5% tolerance lines
  for (double tol : {1e-2, 5e-3}) {
    o << "<line x1=\"" << L << "\" y1=\"" << cy.map(tol) << "\" x2=\"" << L + W << "\" y2=\"" << cy.map(tol)
      << "\" stroke=\"#555\" stroke-dasharray=\"2,3\"/>\n";
    o << "<text x=\"" << L + W - 4 << "\" y=\"" << cy.map(tol) - 4 << "\" text-anchor=\"end\" font-size=\"11\" fill=\"#555\">"
      << fmt(100 * tol) << "%</text>\n";
  }
  // stability limit
  const double xs = 1.0 / limit;
  o << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << cx.map(xs) - L << "\" height=\"" << H
    << "\" fill=\"#f4cccc\" fill-opacity=\"0.6\"/>\n";
  o << "<line x1=\"" << cx.map(xs) << "\" y1=\"" << T << "\" x2=\"" << cx.map(xs) << "\" y2=\"" << T + H
    << "\" stroke=\"black\" stroke-width=\"2\" stroke-dasharray=\"6,4\"/>\n";
  o << "<text x=\"" << cx.map(xs) + 6 << "\" y=\"" << T + 16 << "\" font-size=\"12\">Verlet limit dt/t_c = "
    << fmt(limit, 3) << "</text>\n";
  o << "<text x=\"" << cx.map(xs) + 6 << "\" y=\"" << T + 31 << "\" font-size=\"12\">(" << fmt(xs, 3)
    << " steps per contact); unstable left of it</text>\n";
  for (const Series& s : series) {
    for (bool use_max : {true, false}) {
      std::ostringstream path;
      bool first = true;
      for (double d : dts) {
        const double v = value(s.key, d, use_max);
        if (v < 0) continue;
        path << (first ? "M" : " L") << cx.map(1.0 / d) << "," << cy.map(v);
        first = false;
        if (!use_max) {
          o << "<circle cx=\"" << cx.map(1.0 / d) << "\" cy=\"" << cy.map(v) << "\" r=\"3\" fill=\"" << s.colour << "\"/>\n";
        }
      }
      o << "<path d=\"" << path.str() << "\" fill=\"none\" stroke=\"" << s.colour << "\" stroke-width=\""
        << (use_max ? "1\" stroke-dasharray=\"1,3" : "2") << "\"/>\n";
    }
  }
  o << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W << "\" height=\"" << H
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  o << "<text x=\"" << L + W / 2 << "\" y=\"" << T + H + 42 << "\" text-anchor=\"middle\">"
    << "cost: steps per contact = t_c/dt (log)</text>\n";
  o << "<text transform=\"translate(" << 24 << "," << T + H / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << "relative error, mean over phases, worse radius (log)</text>\n";
  const double lx = L + W + 20;
  double ly = T + 10;
  for (const Series& s : series) {
    o << "<line x1=\"" << lx << "\" y1=\"" << ly << "\" x2=\"" << lx + 24 << "\" y2=\"" << ly << "\" stroke=\"" << s.colour
      << "\" stroke-width=\"3\"/>\n";
    o << "<text x=\"" << lx + 30 << "\" y=\"" << ly + 4 << "\" font-size=\"12\">" << s.label << "</text>\n";
    ly += 22;
  }
  o << "<text x=\"" << lx << "\" y=\"" << ly + 10 << "\" font-size=\"11\" fill=\"#555\">solid: mean over phases</text>\n";
  o << "<text x=\"" << lx << "\" y=\"" << ly + 26 << "\" font-size=\"11\" fill=\"#555\">dotted: max over phases</text>\n";
  o << "<text x=\"" << lx << "\" y=\"" << ly + 42 << "\" font-size=\"11\" fill=\"#555\">errors below 1e-7 drawn at 1e-7</text>\n";
  o << "</svg>\n";
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path out = argc > 1 ? fs::path(argv[1]) : fs::path("docs/speed-accuracy");
  fs::create_directories(out);
  const std::vector<double> stable_dts = {0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05, 0.075,
                                          0.1,   0.15,   0.2,  0.3,   0.4,  0.5,  0.6};
  const double beyond = 0.65;
  const double limit = verlet_stability_limit(kEn);
  std::mt19937_64 rng(20240606);
  std::vector<Row> rows;
  std::vector<double> all = stable_dts;
  all.push_back(beyond);
  for (double dtc : all) {
    for (double r : {0.4, 0.6}) {
      for (Row& row : measure(r, dtc, rng)) rows.push_back(std::move(row));
    }
  }
  std::ofstream csv(out / "microscopic.csv");
  csv << "quantity,radius,dt_over_tc,steps_per_contact,phases,mean_abs_rel_error,max_abs_rel_error,"
         "mean_signed_rel_error,status,note\n";
  for (const Row& r : rows) {
    csv << r.quantity << ',' << r.radius << ',' << r.dt_over_tc << ',' << fmt(1.0 / r.dt_over_tc) << ','
        << r.samples << ',' << fmt(r.mean) << ',' << fmt(r.max) << ','
        << fmt(r.signed_mean) << ',' << (r.stable ? "finite" : "diverged") << ',' << r.note << '\n';
  }
  write_svg(out / "microscopic.svg", rows, stable_dts, limit);
  std::cout << "wrote " << (out / "microscopic.csv").string() << " and " << (out / "microscopic.svg").string()
            << " (" << rows.size() << " rows; Verlet limit dt/t_c = " << fmt(limit) << ")\n";
  return 0;
}
