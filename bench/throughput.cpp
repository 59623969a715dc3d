// chute_throughput: particle-steps per second of the engine on two fixed states
// of the paper's chute (W = 10, L_X = 25.3, N = 12000 mobile grains, k_n = 5.6e6,
// dt = t_c/50 of the smallest pair, skin 0.1):
//
//   dilute  the initial lattice of build_chute, gravity at 70 degrees
//   dense   a bed settled under vertical gravity, then tilted to 50 degrees
//
//   flowing a steadily flowing chute from a real run's checkpoint (--checkpoint FILE,
//           named flowing-<spec name>[-kn<K>]), at that run's own geometry, angle and numerics
//           unless --flow-kn / --flow-dt-over-tc / --flow-skin say otherwise; the
//           grains' positions, velocities and spins are taken, the contact history is
//           not (LAMMPS cannot read it either), so both engines start alike; with
//           --sort-grains its mobile grains are renumbered in cell order first (named
//           ...-sorted), to measure what a spatially sorted numbering would gain
//
// Every state is cached as a LAMMPS data file (atom_style sphere) together with
// a LAMMPS include file of the matching parameters, so that LAMMPS runs on the
// very same grains (bench/lammps/in.chute, driven by bench/run_throughput.sh).
//
// Output: one "state ..." line per state and one "run ..." line per timed run,
// as key=value pairs for the driver script.
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "chute/engine/material.hpp"
#include "chute/engine/particles.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"
#include "lammps_io.hpp"

namespace fs = std::filesystem;
using chute::Particles;

namespace {

using chute::bench::bench_box;
using chute::bench::read_data;
using chute::bench::write_data;
using chute::bench::write_lammps_params;

// cache format version: bump it when the preparation changes
constexpr int kCacheVersion = 2;

// dense-bed preparation (reduced units). Raising k_n on a deep bed lifts it: the
// overlaps, about F/k_n, must shrink all the way up the column, the bed lags
// behind and the ramp pumps (1/2) delta^2 dk_n into it. Every ramp we tried
// (geometric over 2, t_c or 1/k_n linear over 4 time units, damping rates 2 to
// 20) lifted the top by 0.2 to 0.4 d. So the ramp is short, and the bed then
// settles again at the final stiffness, which is where it has to settle anyway.
constexpr double kSoftKn = 2e4;          // settling stiffness [mg/d]
constexpr double kPrepDtOverTc = 0.04;   // dt/t_c(k_n) while preparing
constexpr double kFreeFall = 8.0;        // settling time before extra damping starts
constexpr double kSettleMin = 12.0;      // shortest soft settling time
constexpr double kSettleMax = 40.0;      // longest soft settling time
constexpr double kSettleKe = 1e-5;       // settled: kinetic energy per grain below this [mgd]
constexpr double kDampRate = 2.0;        // extra viscous damping of v and w [1/time]
constexpr double kRampTime = 1.0;        // geometric k_n ramp, soft to paper stiffness
constexpr double kFallBack = 1.6;        // at the final k_n: the lifted bed falls back, damped
constexpr double kQuenchRate = 10.0;     // then stronger damping until settled
constexpr double kQuenchMax = 2.0;       // longest quench
constexpr double kRelaxFree = 0.02;      // last, at the benchmark dt, engine physics only
constexpr double kDenseTheta = 50.0;     // tilt of the dense bed [deg]
constexpr double kDiluteTheta = 70.0;    // spin-up angle of the lattice [deg]

struct Options {
  std::uint64_t steps = 2000;
  int repeat = 3;
  std::vector<int> threads{1, 2};
  std::vector<std::string> states{"dilute", "dense"};
  fs::path cache = CHUTE_BENCH_CACHE;
  bool prepare_only = false;
  bool refresh = false;
  int prep_threads = 2;
  std::int64_t n_mobile = 12000;
  std::uint64_t seed = 1;
  bool independent = false;  // also time T one-thread simulations at once, for each T > 1
  std::vector<fs::path> checkpoints;  // flowing states
  std::optional<double> flow_kn, flow_dt_over_tc, flow_skin;  // their numerics, if not the run's
  bool sort_grains = false;  // flowing states: mobile grains renumbered in cell order
  int build_repeat = 20;     // neighbour builds timed alone after each run, for the rebuild share
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "chute_throughput: " << why << "\n"
            << "usage: chute_throughput [--steps S] [--repeat R] [--threads 1,2] [--states dilute,dense]\n"
            << "                        [--cache DIR] [--prepare-only] [--refresh] [--prep-threads T]\n"
            << "                        [--n N] [--seed SEED] [--independent]\n"
            << "                        [--checkpoint CKPT.h5 ...] [--flow-kn K] [--flow-dt-over-tc F]\n"
            << "                        [--flow-skin S] [--build-repeat B]\n";
  std::exit(2);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, sep)) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

bool has_option(int argc, char** argv, const std::string& name) {
  for (int a = 1; a < argc; ++a) {
    if (argv[a] == name) return true;
  }
  return false;
}

Options parse_options(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto value = [&]() -> std::string {
      if (a + 1 >= argc) usage(arg + " needs a value");
      return argv[++a];
    };
    try {
      if (arg == "--steps") o.steps = std::stoull(value());
      else if (arg == "--repeat") o.repeat = std::stoi(value());
      else if (arg == "--threads") {
        o.threads.clear();
        for (const auto& t : split(value(), ',')) o.threads.push_back(std::stoi(t));
      } else if (arg == "--states") o.states = split(value(), ',');
      else if (arg == "--cache") o.cache = value();
      else if (arg == "--prepare-only") o.prepare_only = true;
      else if (arg == "--refresh") o.refresh = true;
      else if (arg == "--prep-threads") o.prep_threads = std::stoi(value());
      else if (arg == "--n") o.n_mobile = std::stoll(value());
      else if (arg == "--seed") o.seed = std::stoull(value());
      else if (arg == "--independent") o.independent = true;
      else if (arg == "--checkpoint") o.checkpoints.emplace_back(value());
      else if (arg == "--flow-kn") o.flow_kn = std::stod(value());
      else if (arg == "--flow-dt-over-tc") o.flow_dt_over_tc = std::stod(value());
      else if (arg == "--flow-skin") o.flow_skin = std::stod(value());
      else if (arg == "--sort-grains") o.sort_grains = true;
      else if (arg == "--build-repeat") o.build_repeat = std::stoi(value());
      else usage("unknown option " + arg);
    } catch (const std::logic_error&) {
      usage("bad value for " + arg);
    }
  }
  if (o.steps < 1 || o.repeat < 1 || o.prep_threads < 1 || o.build_repeat < 0) {
    usage("steps, repeat and prep-threads must be >= 1, build-repeat >= 0");
  }
  for (int t : o.threads) {
    if (t < 1) usage("thread counts must be >= 1");
  }
  if (!o.checkpoints.empty() && !has_option(argc, argv, "--states")) o.states.clear();
  for (const auto& s : o.states) {
    if (s != "dilute" && s != "dense") usage("unknown state " + s + " (flowing states come from --checkpoint)");
  }
  return o;
}

chute::Spec bench_spec(const Options& o) {
  chute::Spec s;
  s.name = "throughput";
  s.seed = o.seed;
  s.geometry.W = 10.0;
  s.geometry.Lx = 25.3;
  s.geometry.N = o.n_mobile;
  s.numerics.skin = 0.1;
  s.numerics.dt_over_tc = 0.02;
  chute::validate(s);
  return s;
}


// FNV-1a over the initial scene, so that a change of the scene builder
// (lattice, base, size draws, velocities) or of the floating-point code the
// compiler makes of it invalidates the cache.
std::uint64_t scene_hash(const chute::Spec& s) {
  const Particles p = chute::build_chute(s).particles;
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const auto& a) {
    for (double v : a) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      for (int b = 0; b < 8; ++b) {
        h ^= (bits >> (8 * b)) & 0xffu;
        h *= 1099511628211ull;
      }
    }
  };
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.radius}) mix(*a);
  h ^= p.n_frozen;
  h *= 1099511628211ull;
  return h;
}

// The first line of a cached data file: a state is reused only if it matches.
std::string cache_key(const std::string& state, const chute::Spec& s, const std::string& scene) {
  std::ostringstream k;
  k.precision(17);
  k << "chute throughput state " << state << " v" << kCacheVersion << " N=" << *s.geometry.N
    << " seed=" << s.seed << " W=" << s.geometry.W << " Lx=" << s.geometry.Lx
    << " p=" << s.geometry.polydispersity << " kn=" << s.material.kn << " en=" << s.material.en
    << " mu=" << s.material.mu_gg << "/" << s.material.mu_gw << " scene=" << scene;
  return k.str();
}

// ---- state preparation ----

void scale_mobile_velocities(Particles& p, double f) {
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    p.vx[i] *= f; p.vy[i] *= f; p.vz[i] *= f;
    p.wx[i] *= f; p.wy[i] *= f; p.wz[i] *= f;
  }
}

double ke_per_grain(const chute::Simulation& sim) {
  const auto& p = sim.particles();
  return sim.kinetic_energy() / static_cast<double>(p.n - p.n_frozen);
}

// The engine's state with `edit` applied to it (the preparation's extra damping and scaling).
template <class Edit>
void edit_state(chute::Simulation& sim, Edit edit) {
  chute::EngineState s = sim.export_state();
  edit(s);
  sim.restore(s);
}

void damp(chute::Simulation& sim, double rate) {
  edit_state(sim, [&](chute::EngineState& s) { scale_mobile_velocities(s.particles, std::exp(-rate * sim.params().dt)); });
}

// Changes k_n keeping every tangential force: the springs shrink as k_t grows.
void set_stiffness_keeping_friction(chute::Simulation& sim, double kn) {
  const double scale = sim.params().material.kn / kn;
  sim.set_stiffness(kn);
  edit_state(sim, [&](chute::EngineState& s) {
    for (auto* a : {&s.contacts.xi_x, &s.contacts.xi_y, &s.contacts.xi_z}) {
      for (double& v : *a) v *= scale;
    }
    auto& w = s.walls;
    for (auto* a : {&w.lo_x, &w.lo_y, &w.lo_z, &w.hi_x, &w.hi_y, &w.hi_z}) {
      for (double& v : *a) v *= scale;
    }
  });
}

// Runs for `duration` with extra viscous damping at `rate` [1/time] (0: none).
void advance(chute::Simulation& sim, double duration, double rate) {
  const double end = sim.time() + duration;
  while (sim.time() < end) {
    sim.step();
    if (rate > 0) damp(sim, rate);
  }
}

// One line of preparation progress on stderr.
void report(const chute::Simulation& sim, const char* phase) {
  const auto& p = sim.particles();
  std::fprintf(stderr, "dense: %-8s t = %7.3f  k_n = %9.3e  KE per grain = %9.3e  contacts per grain = %.3f\n",
               phase, sim.time(), sim.params().material.kn, ke_per_grain(sim),
               static_cast<double>(sim.contacts()) / static_cast<double>(p.n - p.n_frozen));
}

// Settles the lattice soft under vertical gravity, raises k_n geometrically to
// the paper's value (dt following t_c), then settles the bed again at that stiffness.
Particles prepare_dense(const chute::Spec& spec, int threads) {
  chute::Spec soft = spec;
  soft.material.kn = kSoftKn;
  soft.numerics.dt_over_tc = kPrepDtOverTc;
  chute::EngineParams ep = chute::engine_params(soft, bench_box(spec));
  ep.gravity = {0.0, 0.0, -1.0};
  ep.skin = 0.2;
  ep.threads = threads;
  chute::Simulation sim(chute::build_chute(spec).particles, ep);

  // soft: free fall first, then damped until the bed is at rest
  advance(sim, kFreeFall, 0.0);
  while (sim.time() < kSettleMax) {
    advance(sim, 0.5, kDampRate);
    if (sim.time() >= kSettleMin && ke_per_grain(sim) < kSettleKe) break;
  }
  report(sim, "settled");

  // ramp
  const double t0 = sim.time();
  const double ratio = spec.material.kn / kSoftKn;
  const double dt_soft = ep.dt;
  while (sim.time() < t0 + kRampTime) {
    const double kn = kSoftKn * std::pow(ratio, std::min(1.0, (sim.time() - t0) / kRampTime));
    set_stiffness_keeping_friction(sim, kn);
    sim.set_dt(dt_soft * std::sqrt(kSoftKn / kn));
    sim.step();
    damp(sim, kDampRate);
  }
  set_stiffness_keeping_friction(sim, spec.material.kn);
  sim.set_dt(dt_soft * std::sqrt(kSoftKn / spec.material.kn));
  report(sim, "ramped");

  // settle again at the paper's stiffness
  advance(sim, kFallBack, kDampRate);
  report(sim, "fallen");
  const double t1 = sim.time();
  while (sim.time() < t1 + kQuenchMax) {
    advance(sim, 0.05, kQuenchRate);
    if (ke_per_grain(sim) < kSettleKe) break;
  }
  report(sim, "quenched");
  sim.set_dt(chute::time_step(spec));
  advance(sim, kRelaxFree, 0.0);
  report(sim, "relaxed");
  return sim.particles();
}

struct State {
  std::string name;
  double theta = 0;
  fs::path data;
  Particles particles;
  chute::Spec spec;  // geometry and numerics the state is timed at
};

// Cached as CACHE/STATE-SCENE.data, so that builds with different scenes keep
// their own files; CACHE/STATE.lmp names the file of the latest run.
State load_or_prepare(const std::string& name, const chute::Spec& spec, const Options& o,
                      const std::string& scene) {
  State st;
  st.name = name;
  st.spec = spec;
  st.theta = name == "dense" ? kDenseTheta : kDiluteTheta;
  st.data = o.cache / (name + "-" + scene + ".data");
  const std::string key = cache_key(name, spec, scene);
  std::optional<Particles> cached;
  if (!o.refresh) cached = read_data(st.data, key);
  if (cached) {
    st.particles = std::move(*cached);
  } else {
    const auto t0 = std::chrono::steady_clock::now();
    st.particles = name == "dense" ? prepare_dense(spec, o.prep_threads) : chute::build_chute(spec).particles;
    write_data(st.data, key, st.particles, bench_box(spec));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cerr << name << ": prepared in " << s << " s, cached as " << st.data.string() << "\n";
    // what the benchmark times is the state as read back from the file
    cached = read_data(st.data, key);
    if (!cached) throw std::runtime_error("cannot read back " + st.data.string());
    st.particles = std::move(*cached);
  }
  write_lammps_params(o.cache / (name + ".lmp"), st.data, spec, st.theta);
  return st;
}

// The mobile grains renumbered in the order of 1.5 d cells (z, then y, then x), base grains
// first as before: a flowing run's numbering is scrambled along x after a few passes, and
// this measures what partner gathers in spatial order would gain.
Particles in_cell_order(const Particles& p) {
  std::vector<std::size_t> order(p.n);
  for (std::size_t i = 0; i < p.n; ++i) order[i] = i;
  auto cell = [&p](std::size_t i) {
    const auto c = [](double v) { return static_cast<long>(std::floor(v / 1.5)); };
    return std::tuple(c(p.z[i]), c(p.y[i]), c(p.x[i]), i);
  };
  std::sort(order.begin() + static_cast<long>(p.n_frozen), order.end(),
            [&](std::size_t a, std::size_t b) { return cell(a) < cell(b); });
  Particles q = p;
  for (auto [to, from] : {std::pair{&q.x, &p.x}, {&q.y, &p.y}, {&q.z, &p.z}, {&q.vx, &p.vx}, {&q.vy, &p.vy},
                          {&q.vz, &p.vz}, {&q.wx, &p.wx}, {&q.wy, &p.wy}, {&q.wz, &p.wz}, {&q.fx, &p.fx},
                          {&q.fy, &p.fy}, {&q.fz, &p.fz}, {&q.tx, &p.tx}, {&q.ty, &p.ty}, {&q.tz, &p.tz},
                          {&q.radius, &p.radius}, {&q.mass, &p.mass}, {&q.inv_mass, &p.inv_mass},
                          {&q.inv_inertia, &p.inv_inertia}}) {
    for (std::size_t k = 0; k < p.n; ++k) (*to)[k] = (*from)[order[k]];
  }
  for (std::size_t k = 0; k < p.n; ++k) q.image_x[k] = p.image_x[order[k]];
  return q;
}

// A flowing state: the grains of a real run's checkpoint, written as a LAMMPS data file
// (with its velocities) for the other engine.
State load_flowing(const fs::path& file, const Options& o) {
  const chute::Checkpoint cp = chute::read_checkpoint(file);
  State st;
  st.spec = cp.spec;
  if (o.flow_kn) st.spec.material.kn = *o.flow_kn;
  if (o.flow_dt_over_tc) st.spec.numerics.dt_over_tc = *o.flow_dt_over_tc;
  if (o.flow_skin) st.spec.numerics.skin = *o.flow_skin;
  chute::validate(st.spec);
  st.name = "flowing-" + cp.spec.name;
  if (o.flow_kn) {  // the same grains at another stiffness are another state
    char tag[32];
    std::snprintf(tag, sizeof tag, "-kn%g", *o.flow_kn);
    st.name += tag;
  }
  st.theta = cp.spec.protocol.theta;
  st.particles = o.sort_grains ? in_cell_order(cp.state.particles) : cp.state.particles;
  if (o.sort_grains) st.name += "-sorted";
  st.data = o.cache / (st.name + "-" + std::to_string(cp.state.step) + ".data");
  write_data(st.data, "chute throughput state " + st.name + " from " + file.string(), st.particles,
             bench_box(st.spec));
  write_lammps_params(o.cache / (st.name + ".lmp"), st.data, st.spec, st.theta);
  std::fprintf(stderr, "%s: step %llu, t = %.1f of %s (phase %s)\n", st.name.c_str(),
               static_cast<unsigned long long>(cp.state.step), cp.state.time, file.c_str(),
               chute::to_string(cp.state.phase));
  return st;
}

chute::EngineParams engine_params(const State& st, int threads) {
  const chute::Spec& spec = st.spec;
  chute::EngineParams ep = chute::engine_params(spec, bench_box(spec));
  ep.gravity = chute::gravity_for(st.theta);
  ep.threads = threads;
  return ep;
}

void describe(const State& st) {
  const chute::Spec& spec = st.spec;
  const Particles& p = st.particles;
  chute::Simulation sim(p, engine_params(st, 1));
  const std::size_t mobile = p.n - p.n_frozen;
  std::vector<double> z(p.z.begin() + static_cast<long>(p.n_frozen), p.z.end());
  std::sort(z.begin(), z.end());
  const double z99 = z[static_cast<std::size_t>(0.99 * static_cast<double>(z.size() - 1))];
  std::printf(
      "state name=%s particles=%zu mobile=%zu frozen=%zu theta=%g dt=%.6g skin=%g kn=%g "
      "pairs=%zu contacts=%zu contacts_per_grain=%.3f coordination=%.3f ke_per_grain=%.3g z99=%.2f zmax=%.2f data=%s\n",
      st.name.c_str(), p.n, mobile, p.n_frozen, st.theta, chute::time_step(spec), spec.numerics.skin,
      spec.material.kn, sim.neighbours().pairs(), sim.contacts(),
      static_cast<double>(sim.contacts()) / static_cast<double>(mobile),
      2.0 * static_cast<double>(sim.contacts()) / static_cast<double>(mobile), ke_per_grain(sim), z99,
      z.back(), st.data.string().c_str());
}

// FNV-1a over the bits of the whole dynamic state (grains, springs, wall history): equal
// digests after the same steps mean an engine change kept the trajectory bit for bit. The
// springs are hashed pair by pair, those that carry one, so that which other pairs the
// list holds (its skin, when it was built) does not enter.
std::uint64_t state_digest(const chute::Simulation& sim) {
  std::uint64_t h = 1469598103934665603ull;
  auto add_bits = [&h](std::uint64_t bits) {
    for (int b = 0; b < 64; b += 8) h = (h ^ ((bits >> b) & 0xff)) * 1099511628211ull;
  };
  auto add = [&add_bits](const auto& a) {
    for (double v : a) add_bits(std::bit_cast<std::uint64_t>(v));
  };
  const chute::Particles& p = sim.particles();
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz, &p.tx,
                        &p.ty, &p.tz}) {
    add(*a);
  }
  const chute::NeighbourList& nl = sim.neighbours();
  for (std::size_t i = 0; i + 1 < nl.offset.size(); ++i) {
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      if (nl.xi_x[k] == 0.0 && nl.xi_y[k] == 0.0 && nl.xi_z[k] == 0.0) continue;
      add_bits(i);
      add_bits(nl.partner[k]);
      for (double v : {nl.xi_x[k], nl.xi_y[k], nl.xi_z[k]}) add_bits(std::bit_cast<std::uint64_t>(v));
    }
  }
  const chute::WallHistory& w = sim.wall_history();
  for (const auto* a : {&w.lo_x, &w.lo_y, &w.lo_z, &w.hi_x, &w.hi_y, &w.hi_z}) add(*a);
  return h;
}

// The machine's ceiling for T threads: T one-thread simulations of the state, each on
// its own std::thread, started together. Their summed rate is what T cores give to
// work that never meets, the figure a T-thread run of one simulation can approach.
void time_independent(const State& st, const Options& o, int copies) {
  for (int rep = 0; rep < o.repeat; ++rep) {
    std::vector<std::unique_ptr<chute::Simulation>> sims;
    for (int c = 0; c < copies; ++c) {
      sims.push_back(std::make_unique<chute::Simulation>(st.particles, engine_params(st, 1)));
    }
    std::vector<double> seconds(static_cast<std::size_t>(copies));
    std::vector<std::thread> team;
    for (int c = 0; c < copies; ++c) {
      team.emplace_back([&, c] {
        const auto t0 = std::chrono::steady_clock::now();
        sims[static_cast<std::size_t>(c)]->run(o.steps);
        seconds[static_cast<std::size_t>(c)] =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      });
    }
    for (auto& t : team) t.join();
    const double work = static_cast<double>(st.particles.n) * static_cast<double>(o.steps);
    double sum = 0, slowest = 0;
    std::string each;
    for (double s : seconds) {
      sum += work / s;
      slowest = std::max(slowest, s);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.4e", each.empty() ? "" : ",", work / s);
      each += buf;
    }
    std::printf("run state=%s engine=independent threads=%d rep=%d particles=%zu steps=%llu seconds=%.4f "
                "psps=%.4e paced=%.4e each=%s\n",
                st.name.c_str(), copies, rep + 1, st.particles.n, static_cast<unsigned long long>(o.steps),
                slowest, sum, copies * work / slowest, each.c_str());
    std::fflush(stdout);
  }
}

// Seconds per neighbour build of `sim`'s grains now, on `threads` threads: the median
// of `repeat` builds of a copy of its list (the copy carries the springs over, as the
// run does).
double seconds_per_build(const chute::Simulation& sim, int threads, int repeat) {
  if (repeat < 1) return 0;
  chute::NeighbourList nl = sim.neighbours();
  std::vector<double> s;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    nl.build(sim.particles(), sim.params().box, sim.params().skin, threads);
    s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(s.begin(), s.end());
  return s[s.size() / 2];
}

void time_runs(const State& st, const Options& o) {
  for (int threads : o.threads) {
    if (o.independent && threads > 1) time_independent(st, o, threads);
    for (int rep = 0; rep < o.repeat; ++rep) {
      chute::Simulation sim(st.particles, engine_params(st, threads));
      const std::uint64_t builds0 = sim.neighbours().builds;
      const auto t0 = std::chrono::steady_clock::now();
      sim.run(o.steps);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double psps = static_cast<double>(st.particles.n) * static_cast<double>(o.steps) / s;
      const std::uint64_t builds = sim.neighbours().builds - builds0;
      const double build_s = seconds_per_build(sim, threads, o.build_repeat);
      std::printf("run state=%s engine=chute threads=%d rep=%d particles=%zu steps=%llu seconds=%.4f "
                  "psps=%.4e rebuilds=%llu rebuilds_per_1000=%.1f build_ms=%.3f rebuild_share=%.3f "
                  "contacts=%zu digest=%016llx\n",
                  st.name.c_str(), threads, rep + 1, st.particles.n,
                  static_cast<unsigned long long>(o.steps), s, psps, static_cast<unsigned long long>(builds),
                  1000.0 * static_cast<double>(builds) / static_cast<double>(o.steps), 1e3 * build_s,
                  std::min(1.0, static_cast<double>(builds) * build_s / s), sim.contacts(),
                  static_cast<unsigned long long>(state_digest(sim)));
      std::fflush(stdout);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse_options(argc, argv);
  try {
    const chute::Spec spec = bench_spec(o);
    fs::create_directories(o.cache);
    std::vector<State> states;
    std::ostringstream scene;
    scene << std::hex << scene_hash(spec);
    for (const auto& name : o.states) states.push_back(load_or_prepare(name, spec, o, scene.str()));
    for (const auto& file : o.checkpoints) states.push_back(load_flowing(file, o));
    for (const auto& st : states) describe(st);
    std::fflush(stdout);
    if (o.prepare_only) return 0;
    for (const auto& st : states) time_runs(st, o);
  } catch (const std::exception& e) {
    std::cerr << "chute_throughput: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
