// chute_macro_sweep: the macroscopic half of the speed–accuracy study (issue 6).
//
// One chute scene (W = 5, theta = 55 deg, L_X = 10, a bed about 40 d deep) measured at
// many numerical settings, one factor at a time around a cheap baseline, against a
// reference at the paper's stiffness; the baseline and the paper's settings again at
// theta = 45 deg. Each point costs CPU seconds per simulated time unit and yields Q*, nu0,
// l, V_max and the nu and v_x profiles; the report turns them into errors against the
// reference and draws the Pareto chart.
//
//   chute_macro_sweep list                    the points, with where each starts from
//   chute_macro_sweep run DIR [POINT...]      runs the points (all when none named) into
//                                             DIR/points/POINT.json, skipping finished ones
//   chute_macro_sweep report DIR DOCS         DOCS/macroscopic.csv, DOCS/pareto.svg,
//                                             DOCS/profiles.svg from DIR/points
//
// Points marked "scratch" build the scene and run the paper's protocol (spin-up at 70 deg,
// transient to steady, sampling) and leave their final state in DIR/states/POINT.h5; the
// others start from such a state (Run::start_from), ramp k_n over one time unit, relax
// until the steady test passes again, then sample. A sweep stopped half-way continues
// where it stopped: finished points are skipped.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "chute/analysis/svg_chart.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/run/run.hpp"
#include "chute/run/run_state.hpp"
#include "chute/spec/spec.hpp"
#include "chute/spec/spec_json.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace chute;

namespace {

// ---- the points --------------------------------------------------------------

struct Point {
  std::string name;
  std::string factor;    ///< prep, baseline, reference, paper, repeat, kn, dt, Lx, depth, cheap
  std::string from;      ///< state it starts from (DIR/states/FROM.h5); empty: builds the scene
  double theta = 55;
  double kn = 2e5;
  double dt_over_tc = 0.05;
  double Lx = 10;
  double depth = 40;     ///< bed depth in d (the grain count scales with it)
  double skin = 0.2;     ///< Verlet skin [d]: cost only, never accuracy
  std::string reference; ///< the point it is compared with (empty for preparations)
  std::string baseline;  ///< the point whose settings it varies (empty for preparations)
};

constexpr double kW = 5.0;
constexpr double kRampTime = 1.0;      ///< stiffness ramp of a point [sqrt(d/g)]
constexpr double kSampleTime = 60.0;   ///< sampling period of every measured point [sqrt(d/g)]
constexpr double kSampleInterval = 0.05;  ///< simulated time between samples [sqrt(d/g)]

bool is_prep(const Point& p) { return p.from.empty(); }

/// Preparations build a scene and run the paper's protocol to a steady state (their
/// final state is what the measured points start from); measured points start from a
/// state, ramp k_n, relax until the steady test passes again and sample kSampleTime.
std::vector<Point> points() {
  std::vector<Point> p;
  auto prep = [&](std::string name, double theta, double lx, double depth) {
    p.push_back(Point{std::move(name), "prep", "", theta, 2e5, 0.05, lx, depth, 0.2, "", ""});
  };
  auto add = [&](std::string name, std::string factor, std::string from, double theta, double kn, double dt,
                 double lx, double depth, double skin = 0.2) {
    const bool t45 = theta == 45;
    const bool around_cheap = factor == "skin";
    p.push_back(Point{std::move(name), std::move(factor), std::move(from), theta, kn, dt, lx, depth, skin,
                      t45 ? "paper45" : "ref55", around_cheap ? "cheap55" : t45 ? "base45" : "base55"});
  };
  prep("prep55", 55, 10, 40);
  prep("prepLx6", 55, 6, 40);
  prep("prepLx25.3", 55, 25.3, 40);
  prep("prepDepth20", 55, 10, 20);
  prep("prepDepth60", 55, 10, 60);
  prep("prep45", 45, 10, 40);
  // theta = 55: baseline, reference (tightest), the paper's settings, one factor at a time
  add("base55", "baseline", "prep55", 55, 2e5, 0.05, 10, 40);
  add("repeat55", "repeat", "base55", 55, 2e5, 0.05, 10, 40);  // the baseline again, 60 time units later
  add("ref55", "reference", "prep55", 55, 5.6e6, 0.02, 10, 40);
  add("ref55b", "reference", "ref55", 55, 5.6e6, 0.02, 10, 40);  // the reference's next 60 time units
  add("paper55", "paper", "prepLx25.3", 55, 5.6e6, 0.05, 25.3, 40);
  add("kn5.6e6", "kn", "prep55", 55, 5.6e6, 0.05, 10, 40);
  add("kn1e6", "kn", "prep55", 55, 1e6, 0.05, 10, 40);
  add("kn1e5", "kn", "prep55", 55, 1e5, 0.05, 10, 40);
  add("kn1e4", "kn", "prep55", 55, 1e4, 0.05, 10, 40);
  add("dt0.02", "dt", "prep55", 55, 2e5, 0.02, 10, 40);
  add("dt0.1", "dt", "prep55", 55, 2e5, 0.1, 10, 40);
  add("dt0.2", "dt", "prep55", 55, 2e5, 0.2, 10, 40);
  add("Lx6", "Lx", "prepLx6", 55, 2e5, 0.05, 6, 40);
  add("Lx25.3", "Lx", "prepLx25.3", 55, 2e5, 0.05, 25.3, 40);
  add("depth20", "depth", "prepDepth20", 55, 2e5, 0.05, 10, 20);
  add("depth60", "depth", "prepDepth60", 55, 2e5, 0.05, 10, 60);
  add("cheap55", "cheap", "prep55", 55, 1e5, 0.1, 10, 40);
  // the skin changes the cost only (the list is exact): fewer rebuilds against longer lists
  add("skin0.4", "skin", "prep55", 55, 1e5, 0.1, 10, 40, 0.4);
  add("skin0.8", "skin", "prep55", 55, 1e5, 0.1, 10, 40, 0.8);
  // theta = 45 (regime I/II boundary): the baseline and the paper's stiffness
  add("base45", "baseline", "prep45", 45, 2e5, 0.05, 10, 40);
  add("paper45", "reference", "prep45", 45, 5.6e6, 0.05, 10, 40);
  add("cheap45", "cheap", "prep45", 45, 1e5, 0.1, 10, 40);
  return p;
}

const Point* find_point(const std::vector<Point>& all, const std::string& name) {
  for (const Point& p : all) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

Spec spec_for(const Point& pt) {
  Spec s;
  s.name = pt.name;
  s.seed = 1;
  s.geometry.W = kW;
  s.geometry.Lx = pt.Lx;
  s.geometry.N = static_cast<std::int64_t>(std::llround(default_grain_count(s.geometry) * pt.depth / 40.0));
  s.material.kn = pt.kn;
  s.numerics.dt_over_tc = pt.dt_over_tc;
  s.numerics.threads = 1;
  s.numerics.skin = pt.skin;
  s.protocol.theta = pt.theta;
  if (is_prep(pt)) {
    s.protocol.theta_start = 70;
    s.protocol.t_start = 30;
    s.protocol.t_transient_max = 300;
    s.protocol.steady_window = 10;
    s.protocol.t_sample = 25;
  } else {
    // a perturbed steady state: the steady test over two 5-unit windows after the ramp
    s.protocol.t_transient_max = 60;
    s.protocol.steady_window = 5;
    s.protocol.t_sample = kSampleTime;
  }
  s.sampling.every = std::max(1, static_cast<int>(std::lround(kSampleInterval / time_step(s))));
  return s;
}

// ---- running ------------------------------------------------------------------

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// CPU time and steps of the sampling phase.
class CostMeter : public RunObserver {
 public:
  void on_phase(Phase p, const Simulation& sim) override {
    if (p == Phase::sampling) {
      cpu0_ = cpu_seconds();
      t0_ = sim.time();
      step0_ = sim.step_count();
    } else if (p == Phase::done && cpu0_ >= 0) {
      cpu_ = cpu_seconds() - cpu0_;
      time_ = sim.time() - t0_;
      steps_ = sim.step_count() - step0_;
    }
  }
  double cpu() const { return cpu_; }
  double time() const { return time_; }
  std::uint64_t steps() const { return steps_; }

 private:
  double cpu0_ = -1, t0_ = 0, cpu_ = 0, time_ = 0;
  std::uint64_t step0_ = 0, steps_ = 0;
};

void write_atomically(const fs::path& file, const std::string& text) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream o(tmp);
    o << text;
    if (!o) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, file);
}

int run_point(const fs::path& dir, const Point& pt) {
  const fs::path out = dir / "points" / (pt.name + ".json");
  if (is_prep(pt) && fs::exists(dir / "states" / (pt.name + ".h5"))) {
    std::cout << pt.name << ": state exists already\n";
    return 0;
  }
  if (fs::exists(out)) {
    std::cout << pt.name << ": done already\n";
    return 0;
  }
  const Spec spec = spec_for(pt);
  Run run(spec);
  CostMeter meter;
  run.add_observer(&meter);
  const double cpu_start = cpu_seconds();
  if (!pt.from.empty()) {
    const fs::path state_file = dir / "states" / (pt.from + ".h5");
    if (!fs::exists(state_file)) {
      std::cerr << pt.name << ": needs " << state_file << " (run point " << pt.from << " first)\n";
      return 1;
    }
    const Checkpoint ck = read_checkpoint(state_file);
    run.start_from(ck.state, kRampTime);
  }
  std::cout << pt.name << ": " << (pt.from.empty() ? "from scratch" : "from " + pt.from) << ", N = "
            << *spec.geometry.N << ", dt = " << time_step(spec) << std::endl;
  const Status status = run.execute();
  const double cpu_total = cpu_seconds() - cpu_start;
  write_checkpoint(run, dir / "states" / (pt.name + ".h5"));  // a later point may start from it

  json j = run.result();
  j.erase("series");  // not needed by the report; keeps the files small
  j["sweep"] = {{"name", pt.name},
                {"factor", pt.factor},
                {"from", pt.from.empty() ? json(nullptr) : json(pt.from)},
                {"reference", pt.reference},
                {"baseline", pt.baseline},
                {"theta", pt.theta},
                {"kn", pt.kn},
                {"dt_over_tc", pt.dt_over_tc},
                {"Lx", pt.Lx},
                {"depth", pt.depth},
                {"skin", pt.skin},
                {"N", *spec.geometry.N},
                {"status", to_string(status)},
                {"cpu_s_total", cpu_total},
                {"cpu_s_sampling", meter.cpu()},
                {"t_sampling", meter.time()},
                {"steps_sampling", meter.steps()},
                {"cpu_s_per_time", meter.time() > 0 ? meter.cpu() / meter.time() : 0.0},
                {"steps_per_time", meter.time() > 0 ? static_cast<double>(meter.steps()) / meter.time() : 0.0},
                {"particle_steps_per_time",
                 meter.time() > 0 ? static_cast<double>(meter.steps()) * static_cast<double>(run.simulation().particles().n) /
                                        meter.time()
                                  : 0.0}};
  write_atomically(out, j.dump(1));
  std::cout << pt.name << ": " << to_string(status) << " after t = " << run.simulation().time() << ", "
            << cpu_total << " CPU s (" << meter.cpu() / std::max(meter.time(), 1e-12) << " per time unit sampling)"
            << std::endl;
  return status == Status::steady ? 0 : 1;
}

int cmd_run(const fs::path& dir, std::vector<std::string> names) {
  const auto all = points();
  if (names.empty()) {
    for (const Point& p : all) names.push_back(p.name);
  }
  fs::create_directories(dir / "points");
  fs::create_directories(dir / "states");
  int failures = 0;
  for (const std::string& n : names) {
    const Point* p = find_point(all, n);
    if (!p) {
      std::cerr << "no point named " << n << "\n";
      return 2;
    }
    try {
      failures += run_point(dir, *p);
    } catch (const std::exception& e) {
      std::cerr << n << ": " << e.what() << "\n";
      ++failures;
    }
  }
  return failures == 0 ? 0 : 1;
}

int cmd_list() {
  for (const Point& p : points()) {
    const Spec s = spec_for(p);
    std::printf("%-11s %-9s theta %2.0f  kn %-7.3g dt/tc %-5.3g Lx %-5.3g depth %2.0f skin %-4.2g N %5lld  from %s\n",
                p.name.c_str(), p.factor.c_str(), p.theta, p.kn, p.dt_over_tc, p.Lx, p.depth, p.skin,
                static_cast<long long>(*s.geometry.N), p.from.empty() ? "scratch" : p.from.c_str());
  }
  return 0;
}

// ---- the report -----------------------------------------------------------------

/// A scalar with its block-averaging uncertainty (NaN when missing).
struct Measured {
  double value = std::nan(""), unc = std::nan("");
};

/// One finished point as the report needs it.
struct Outcome {
  Point pt;
  std::string status;
  double cost = 0;                 ///< CPU s per simulated time unit, sampling phase
  double particle_steps = 0;       ///< particle-steps per simulated time unit
  std::map<std::string, Measured> q;
  std::vector<double> depth, nu, vx;  ///< profiles by depth below the surface (tanh fit's z0)
};

const std::vector<std::string> kQuantities = {"Q_star", "nu0", "l", "V_max"};

Measured scalar(const json& scalars, const std::string& key) {
  Measured m;
  if (!scalars.contains(key)) return m;
  const json& v = scalars.at(key);
  if (v.contains("value") && v.at("value").is_number()) m.value = v.at("value").get<double>();
  if (v.contains("uncertainty") && v.at("uncertainty").is_number()) m.unc = v.at("uncertainty").get<double>();
  return m;
}

std::vector<double> numbers(const json& a) {
  std::vector<double> v;
  if (!a.is_array()) return v;
  for (const json& x : a) v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
  return v;
}

std::optional<Outcome> load(const fs::path& dir, const Point& pt) {
  const fs::path file = dir / "points" / (pt.name + ".json");
  if (!fs::exists(file)) return std::nullopt;
  std::ifstream in(file);
  const json j = json::parse(in);
  Outcome o;
  o.pt = pt;
  o.status = j.at("status").get<std::string>();
  o.cost = j.at("sweep").at("cpu_s_per_time").get<double>();
  o.particle_steps = j.at("sweep").at("particle_steps_per_time").get<double>();
  if (j.contains("scalars") && j.at("scalars").is_object()) {
    for (const std::string& k : kQuantities) o.q[k] = scalar(j.at("scalars"), k);
  }
  if (j.contains("profiles") && j.at("profiles").is_object()) {
    const json& p = j.at("profiles");
    o.depth = numbers(p.at("depth"));
    o.nu = numbers(p.at("nu"));
    o.vx = numbers(p.at("vx"));
  }
  return o;
}

/// Relative difference a/b - 1 with the uncertainty of the ratio (independent errors).
Measured relative(const Measured& a, const Measured& b) {
  Measured r;
  if (!std::isfinite(a.value) || !std::isfinite(b.value) || b.value == 0) return r;
  r.value = a.value / b.value - 1.0;
  const double ua = std::isfinite(a.unc) ? a.unc / b.value : 0.0;
  const double ub = std::isfinite(b.unc) ? b.unc * a.value / (b.value * b.value) : 0.0;
  r.unc = std::hypot(ua, ub);
  return r;
}

/// Linear interpolation of y(x) at x0 (x increasing or decreasing); NaN outside.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double x0) {
  for (std::size_t k = 0; k + 1 < x.size(); ++k) {
    const double a = x[k], b = x[k + 1];
    if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(y[k]) || !std::isfinite(y[k + 1])) continue;
    if ((x0 - a) * (x0 - b) <= 0 && a != b) return y[k] + (y[k + 1] - y[k]) * (x0 - a) / (b - a);
  }
  return std::nan("");
}

/// RMS difference of a profile from the reference's over the reference's slabs that are
/// dense enough (nu >= 0.05 nu0) and at least 3 d above the base, in units of `scale`.
double profile_rms(const Outcome& a, const Outcome& ref, std::vector<double> Outcome::*field, double scale) {
  const double nu0 = ref.q.at("nu0").value;
  double sum = 0;
  int count = 0;
  const auto& ra = ref.*field;
  for (std::size_t k = 3; k < ref.depth.size(); ++k) {
    if (!std::isfinite(ref.depth[k]) || !(ref.nu[k] >= 0.05 * nu0)) continue;
    const double v = interpolate(a.depth, a.*field, ref.depth[k]);
    if (!std::isfinite(v)) continue;
    sum += (v - ra[k]) * (v - ra[k]);
    ++count;
  }
  return count > 0 ? std::sqrt(sum / count) / scale : std::nan("");
}

std::string colour_of(const std::string& factor) {
  if (factor == "kn") return "#1f77b4";
  if (factor == "dt") return "#d62728";
  if (factor == "Lx") return "#2ca02c";
  if (factor == "depth") return "#9467bd";
  if (factor == "repeat") return "#8c564b";
  if (factor == "baseline") return "black";
  if (factor == "paper") return "#ff7f0e";
  if (factor == "cheap") return "#e377c2";
  if (factor == "skin") return "#17becf";
  return "#7f7f7f";
}

std::string csv_number(double v) { return std::isfinite(v) ? svg::fmt(v, 6) : ""; }

void write_csv(const fs::path& file, const std::vector<Outcome>& all, const std::map<std::string, Outcome>& by_name) {
  std::ofstream o(file);
  o << "name,factor,theta,kn,dt_over_tc,Lx,depth,skin,N,from,status,cpu_s_per_time,particle_steps_per_time,"
       "speedup_vs_reference";
  for (const std::string& q : kQuantities) {
    o << "," << q << "," << q << "_unc," << q << "_err," << q << "_err_unc," << q << "_vs_base," << q << "_vs_base_unc";
  }
  o << ",nu_profile_rms,vx_profile_rms\n";
  for (const Outcome& a : all) {
    const Outcome& ref = by_name.at(a.pt.reference);
    const Outcome* base = by_name.count(a.pt.baseline) ? &by_name.at(a.pt.baseline) : nullptr;
    o << a.pt.name << "," << a.pt.factor << "," << a.pt.theta << "," << a.pt.kn << "," << a.pt.dt_over_tc << ","
      << a.pt.Lx << "," << a.pt.depth << "," << a.pt.skin << "," << *spec_for(a.pt).geometry.N << "," << (a.pt.from.empty() ? "scratch" : a.pt.from)
      << "," << a.status << "," << csv_number(a.cost) << "," << csv_number(a.particle_steps) << ","
      << csv_number(ref.cost / a.cost);
    for (const std::string& q : kQuantities) {
      const Measured e = relative(a.q.at(q), ref.q.at(q));
      const Measured eb = base ? relative(a.q.at(q), base->q.at(q)) : Measured{};
      o << "," << csv_number(a.q.at(q).value) << "," << csv_number(a.q.at(q).unc) << "," << csv_number(e.value) << ","
        << csv_number(e.unc) << "," << csv_number(eb.value) << "," << csv_number(eb.unc);
    }
    o << "," << csv_number(profile_rms(a, ref, &Outcome::nu, ref.q.at("nu0").value)) << ","
      << csv_number(profile_rms(a, ref, &Outcome::vx, ref.q.at("V_max").value)) << "\n";
  }
}

// Pareto chart: one panel per quantity, |relative error against the reference| against
// CPU seconds per simulated time unit, the non-dominated points joined.
void write_pareto(const fs::path& file, const std::vector<Outcome>& all, const std::map<std::string, Outcome>& by_name,
                  double theta) {
  const double pw = 430, ph = 300, ml = 80, mt = 60, gapx = 110, gapy = 90;
  svg::Doc doc(ml + 2 * pw + gapx + 40, mt + 2 * ph + gapy + 110);
  double c0 = 1e300, c1 = 0;
  for (const Outcome& a : all) {
    if (a.pt.theta != theta) continue;
    c0 = std::min(c0, a.cost);
    c1 = std::max(c1, a.cost);
  }
  c0 = std::pow(10.0, std::floor(std::log10(c0 / 1.3)));
  c1 = std::pow(10.0, std::ceil(std::log10(c1 * 1.3)));
  const double e_floor = 1e-3;
  const std::map<std::string, std::string> titles = {
      {"Q_star", "flow rate Q*"}, {"nu0", "bulk volume fraction nu0"}, {"l", "length l"}, {"V_max", "V_max"}};
  doc.text(ml + pw + 0.5 * gapx, 24,
           "W = 5, theta = " + svg::fmt(theta) + " deg: error against cost, one factor at a time (reference: k_n = 5.6e6, dt/t_c = " +
               (theta == 45 ? std::string("0.05") : std::string("0.02")) + ", L_X = 10)",
           "middle", 15);
  for (std::size_t k = 0; k < kQuantities.size(); ++k) {
    const std::string& q = kQuantities[k];
    const double x0 = ml + static_cast<double>(k % 2) * (pw + gapx), y0 = mt + static_cast<double>(k / 2) * (ph + gapy);
    const svg::Axis ax{c0, c1, true, x0, x0 + pw};
    const svg::Axis ay{e_floor, 1.0, true, y0 + ph, y0};
    doc.frame(ax, ay, "CPU s per simulated time unit (log)", "|relative error| (log)", titles.at(q));
    doc.line(x0, ay.map(0.05), x0 + pw, ay.map(0.05), "#555", 1, "4,3");
    doc.text(x0 + pw - 4, ay.map(0.05) - 4, "5 %", "end", 10, "#555");
    std::vector<std::pair<double, double>> front;  // (cost, error) of the points drawn
    for (const Outcome& a : all) {
      if (a.pt.theta != theta) continue;
      const Outcome& ref = by_name.at(a.pt.reference);
      if (a.pt.factor == "reference") {
        if (a.pt.name == a.pt.reference) {
          doc.line(ax.map(a.cost), y0, ax.map(a.cost), y0 + ph, "#999", 1, "2,2");
          doc.text(ax.map(a.cost) - 3, y0 + 12, "reference", "end", 10, "#555");
        }
        continue;
      }
      const Measured e = relative(a.q.at(q), ref.q.at(q));
      if (!std::isfinite(e.value)) continue;
      const double err = std::max(std::fabs(e.value), e_floor);
      const double hi = std::min(std::fabs(e.value) + e.unc, 1.0);
      const double lo = std::max(std::fabs(e.value) - e.unc, e_floor);
      const double px = ax.map(a.cost);
      doc.line(px, ay.map(lo), px, ay.map(std::max(hi, lo)), colour_of(a.pt.factor), 1);
      doc.circle(px, ay.map(err), 4, colour_of(a.pt.factor));
      doc.text(px + 6, ay.map(err) + 4, a.pt.name, "start", 9, "#333");
      front.emplace_back(a.cost, err);
    }
    std::sort(front.begin(), front.end());
    std::vector<std::pair<double, double>> pareto;
    double best = 1e300;
    for (const auto& [c, e] : front) {
      if (e < best) {
        pareto.emplace_back(ax.map(c), ay.map(e));
        best = e;
      }
    }
    doc.polyline(pareto, "#ff7f0e", 1.5, "5,3");
  }
  // legend
  double lx = ml, ly = mt + 2 * ph + gapy + 50;
  for (const std::string f : {"baseline", "repeat", "kn", "dt", "Lx", "depth", "paper", "cheap", "skin"}) {
    doc.circle(lx + 5, ly - 4, 4, colour_of(f));
    doc.text(lx + 14, ly, f == "kn" ? "k_n" : f == "dt" ? "dt/t_c" : f == "Lx" ? "L_X" : f == "depth" ? "bed depth" : f, "start", 12);
    lx += 95;
  }
  doc.text(ml, ly + 22,
           "bars: +- one standard error of the difference (block averages of both runs); errors below 0.1 % drawn at 0.1 %; "
           "dashed orange: the cheapest point for each accuracy (Pareto front)",
           "start", 11, "#555");
  std::ofstream(file) << doc.str();
}

// nu and v_x against depth for the points that change them most, over the reference.
void write_profiles(const fs::path& file, const std::map<std::string, Outcome>& by_name) {
  const std::vector<std::string> shown = {"ref55", "base55", "kn1e4", "kn1e5", "kn1e6", "kn5.6e6", "dt0.2", "Lx6", "Lx25.3", "depth20"};
  const std::vector<std::string> colours = {"black", "#555", "#c6dbef", "#6baed6", "#2171b5", "#08306b",
                                            "#d62728", "#98df8a", "#2ca02c", "#9467bd"};
  const double pw = 360, ph = 460, ml = 80, mt = 60, gapx = 100;
  svg::Doc doc(ml + 2 * pw + gapx + 200, mt + ph + 80);
  double vmax = 0;
  for (const auto& n : shown) {
    if (!by_name.count(n)) continue;
    const Outcome& o = by_name.at(n);
    for (std::size_t k = 0; k < o.vx.size(); ++k) {
      if (std::isfinite(o.vx[k]) && std::isfinite(o.depth[k]) && o.depth[k] >= -5) vmax = std::max(vmax, o.vx[k]);
    }
  }
  const svg::Axis ynu{-5, 30, false, mt, mt + ph};
  const svg::Axis anu{0, 0.7, false, ml, ml + pw};
  const svg::Axis avx{0, std::ceil(vmax), false, ml + pw + gapx, ml + 2 * pw + gapx};
  doc.text(ml + pw + 0.5 * gapx, 24, "W = 5, theta = 55 deg: profiles against depth below the surface (z0 of the tanh fit)",
           "middle", 15);
  doc.frame(anu, ynu, "volume fraction nu", "depth (d), downwards", "nu");
  doc.frame(avx, ynu, "v_x (sqrt(gd))", "depth (d), downwards", "v_x");
  double ly = mt + 10;
  for (std::size_t k = 0; k < shown.size(); ++k) {
    if (!by_name.count(shown[k])) continue;
    const Outcome& o = by_name.at(shown[k]);
    std::vector<std::pair<double, double>> pn, pv;
    for (std::size_t s = 0; s < o.depth.size(); ++s) {
      if (!std::isfinite(o.depth[s]) || !ynu.inside(o.depth[s])) continue;
      pn.emplace_back(anu.map(o.nu[s]), ynu.map(o.depth[s]));
      pv.emplace_back(avx.map(o.vx[s]), ynu.map(o.depth[s]));
    }
    const double w = k == 0 ? 2.5 : 1.5;
    doc.polyline(pn, colours[k], w);
    doc.polyline(pv, colours[k], w);
    const double lx = ml + 2 * pw + gapx + 20;
    doc.line(lx, ly, lx + 24, ly, colours[k], 3);
    doc.text(lx + 30, ly + 4, shown[k], "start", 12);
    ly += 20;
  }
  std::ofstream(file) << doc.str();
}


int report(const fs::path& dir, const fs::path& docs) {
  std::vector<Outcome> all;
  std::map<std::string, Outcome> by_name;
  fs::create_directories(docs);
  for (const Point& p : points()) {
    if (is_prep(p)) continue;
    auto o = load(dir, p);
    if (!o) {
      std::cerr << "report: point " << p.name << " has not run (no " << (dir / "points" / (p.name + ".json")) << ")\n";
      continue;
    }
    if (o->q.empty()) {
      std::cerr << "report: point " << p.name << " has no scalars (status " << o->status << "), left out\n";
      continue;
    }
    by_name[p.name] = *o;
    all.push_back(*o);
  }
  // Run-to-run scatter: the same settings over two consecutive sampling periods. Block
  // errors miss fluctuations slower than a block; these pairs measure them. The
  // reference becomes the mean of its two periods, with the larger of the two estimates
  // of its uncertainty.
  std::ofstream scatter(docs / "scatter.csv");
  scatter << "first,second,quantity,first_value,second_value,relative_scatter_per_run,block_estimate\n";
  for (const auto& [a_name, b_name] : std::vector<std::pair<std::string, std::string>>{{"base55", "repeat55"}, {"ref55", "ref55b"}}) {
    if (!by_name.count(a_name) || !by_name.count(b_name)) continue;
    const Outcome& a = by_name.at(a_name);
    const Outcome& b = by_name.at(b_name);
    for (const std::string& q : kQuantities) {
      const Measured& x = a.q.at(q);
      const Measured& y = b.q.at(q);
      const double mean = 0.5 * (x.value + y.value);
      scatter << a_name << "," << b_name << "," << q << "," << csv_number(x.value) << "," << csv_number(y.value) << ","
              << csv_number(std::fabs(x.value - y.value) / std::sqrt(2.0) / mean) << ","
              << csv_number(std::hypot(x.unc, y.unc) / std::sqrt(2.0) / mean) << "\n";
    }
  }
  if (by_name.count("ref55") && by_name.count("ref55b")) {
    Outcome& r = by_name.at("ref55");
    const Outcome& b = by_name.at("ref55b");
    for (const std::string& q : kQuantities) {
      Measured& x = r.q.at(q);
      const Measured& y = b.q.at(q);
      const double spread = 0.5 * std::fabs(x.value - y.value);
      x.unc = std::max(0.5 * std::hypot(x.unc, y.unc), spread);
      x.value = 0.5 * (x.value + y.value);
    }
    if (r.depth.size() == b.depth.size()) {
      for (std::size_t k = 0; k < r.depth.size(); ++k) {
        r.depth[k] = 0.5 * (r.depth[k] + b.depth[k]);
        r.nu[k] = 0.5 * (r.nu[k] + b.nu[k]);
        r.vx[k] = 0.5 * (r.vx[k] + b.vx[k]);
      }
    }
    r.cost = 0.5 * (r.cost + b.cost);
    for (Outcome& o : all) {
      if (o.pt.name == "ref55") o = r;
    }
  }
  std::vector<Outcome> usable;
  for (const Outcome& o : all) {
    if (by_name.count(o.pt.reference)) usable.push_back(o);
    else std::cerr << "report: " << o.pt.name << " left out: its reference " << o.pt.reference << " is missing\n";
  }
  if (usable.empty()) {
    std::cerr << "report: nothing to report\n";
    return 1;
  }
  write_csv(docs / "macroscopic.csv", usable, by_name);
  for (double theta : {55.0, 45.0}) {
    const bool any = std::any_of(usable.begin(), usable.end(), [&](const Outcome& o) { return o.pt.theta == theta; });
    if (any) write_pareto(docs / ("pareto" + svg::fmt(theta) + ".svg"), usable, by_name, theta);
  }
  write_profiles(docs / "profiles55.svg", by_name);
  std::cout << "wrote " << (docs / "macroscopic.csv").string() << ", pareto55.svg, pareto45.svg, profiles55.svg ("
            << usable.size() << " points)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  const char* usage =
      "usage: chute_macro_sweep list\n"
      "       chute_macro_sweep run DIR [POINT...]\n"
      "       chute_macro_sweep report DIR DOCS\n";
  if (args.empty()) {
    std::fprintf(stderr, "%s", usage);
    return 2;
  }
  if (args[0] == "list") return cmd_list();
  if (args[0] == "run" && args.size() >= 2) {
    return cmd_run(args[1], std::vector<std::string>(args.begin() + 2, args.end()));
  }
  if (args[0] == "report" && args.size() == 3) return report(args[1], args[2]);
  std::fprintf(stderr, "%s", usage);
  return 2;
}

