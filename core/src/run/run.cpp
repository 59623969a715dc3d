#include "chute/run/run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <nlohmann/json.hpp>

#include "chute/measure/profiles.hpp"
#include "chute/measure/results_json.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec_json.hpp"

namespace chute {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::spinup: return "spinup";
    case Phase::transient: return "transient";
    case Phase::sampling: return "sampling";
    case Phase::done: return "done";
  }
  return "?";
}

const char* to_string(Status s) {
  switch (s) {
    case Status::running: return "running";
    case Status::steady: return "steady";
    case Status::jammed: return "jammed";
    case Status::not_steady: return "not_steady";
    case Status::capped: return "capped";
    case Status::interrupted: return "interrupted";
    case Status::failed: return "failed";
  }
  return "?";
}

std::optional<Phase> phase_from(std::string_view name) {
  for (Phase p : {Phase::spinup, Phase::transient, Phase::sampling, Phase::done}) {
    if (name == to_string(p)) return p;
  }
  return std::nullopt;
}

std::optional<Status> status_from(std::string_view name) {
  for (Status s : {Status::running, Status::steady, Status::jammed, Status::not_steady, Status::capped,
                   Status::interrupted, Status::failed}) {
    if (name == to_string(s)) return s;
  }
  return std::nullopt;
}

namespace {
constexpr double kUnstableOverlap = 0.5;  ///< deepest grain–grain overlap a run may reach [d]
constexpr double kSoftOverlap = 0.01;     ///< mean overlap above which volume fractions are biased [d]
constexpr double kAutoLowestMeasuredTheta = 45.0;  ///< lowest angle the auto numerics were checked at [deg]
}  // namespace

Run::Run(Spec spec)
    : spec_((validate(spec), std::move(spec))),
      dt_(time_step(spec_)),
      guard_(spec_, dt_),
      series_(std::make_unique<DiagnosticSeries>(
          dt_, spec_.protocol.t_start + spec_.protocol.t_transient_max + spec_.protocol.t_sample,
          spec_.protocol.watch_bed ? std::optional(measure::BedProbe::for_spec(spec_)) : std::nullopt)),
      steady_(std::make_unique<SteadyStateDetector>(spec_.protocol, *series_, dt_)) {
  ChuteScene scene = build_chute(spec_);
  rng_state_ = scene.rng_state;
  sim_ = std::make_unique<Simulation>(std::move(scene.particles), engine_params(spec_, scene.box));
  sampler_ = std::make_unique<measure::ProfileSampler>(measure::sampler_config(spec_));
  observers_ = {&guard_, series_.get(), steady_.get(), sampler_.get()};
}

Run::~Run() = default;


// A state that cannot be right: non-finite energy, or a grain below the base or outside
// the sidewalls (by more than half a radius). Sets the diagnostic and returns false.
bool Run::health_check() {
  const Particles& p = sim_->particles();
  char buf[256];
  if (!std::isfinite(series_->points().back().ke_per_grain)) {
    std::snprintf(buf, sizeof buf, "kinetic energy is not finite at t = %.4f (step %llu): the integration blew up",
                  sim_->time(), static_cast<unsigned long long>(sim_->step_count()));
    diagnostic_ = buf;
    return false;
  }
  // an overlap this deep is no granular contact: the springs are far too soft for the
  // load, or the integration has gone unstable
  const Simulation::OverlapStats ov = sim_->overlaps();
  if (ov.max > kUnstableOverlap) {
    std::snprintf(buf, sizeof buf,
                  "grains %zu and %zu overlap by %.3g d (more than %.2g d) at t = %.4f (step %llu): unstable or far "
                  "too soft; try numerics.dt_over_tc <= %.3g or a larger material.kn",
                  ov.i, ov.j, ov.max, kUnstableOverlap, sim_->time(),
                  static_cast<unsigned long long>(sim_->step_count()), 0.5 * spec_.numerics.dt_over_tc);
    diagnostic_ = buf;
    return false;
  }
  const double hw = sim_->params().box.half_w;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    const bool below = p.z[i] < 0.0;
    const bool outside = sim_->params().box.walls && std::fabs(p.y[i]) > hw - 0.5 * p.radius[i];
    if (below || outside) {
      std::snprintf(buf, sizeof buf, "grain %zu %s at t = %.4f (x %.3f, y %.3f, z %.3f)", i,
                    below ? "fell through the base" : "left the gap between the sidewalls", sim_->time(),
                    p.x[i], p.y[i], p.z[i]);
      diagnostic_ = buf;
      return false;
    }
  }
  return true;
}

void Run::enter(Phase p) {
  phase_ = p;
  phase_start_step_ = sim_->step_count();
  if (p == Phase::transient) sim_->set_gravity(gravity_for(spec_.protocol.theta));
  for (auto* o : observers_) o->on_phase(p, *sim_);
}

void Run::record_series() {
  const SeriesPoint& pt = series_->record(*sim_);
  for (auto* o : observers_) o->on_series(pt);
}

// The sampling period put to the test the transient passed, on its two halves: the
// mean kinetic energy per grain and the outflow rate must each change by less than
// steady_tol (with floors of jam_ke and of two grain masses over a half). A flow declared
// steady while it still drifts slowly fails it, and its block uncertainties, which measure
// the scatter about the period's mean, do not include the drift.
std::string Run::sampling_drift() const {
  const double steady_time = steady_->steady_time();
  if (steady_time < 0) return {};
  const auto& pr = spec_.protocol;
  const std::vector<SeriesPoint>& series = series_->points();
  std::size_t first = 0;
  while (first < series.size() && series[first].t < steady_time - 0.5 * dt_) ++first;
  const std::size_t end = series.size();
  if (end < first + 5) return {};  // too short to split into halves of two points or more
  const std::size_t mid = first + (end - first) / 2;
  double m1 = 0, m2 = 0;
  for (std::size_t k = first; k < mid; ++k) m1 += series[k].ke_per_grain;
  for (std::size_t k = mid; k < end; ++k) m2 += series[k].ke_per_grain;
  m1 /= static_cast<double>(mid - first);
  m2 /= static_cast<double>(end - mid);
  const double t1 = series[mid].t - series[first].t, t2 = series[end - 1].t - series[mid].t;
  const double q1 = (series[mid].outflow - series[first].outflow) / t1;
  const double q2 = (series[end - 1].outflow - series[mid].outflow) / t2;
  if (steady::within_tolerance(m1, m2, pr.steady_tol, pr.jam_ke) &&
      steady::within_tolerance(q1, q2, pr.steady_tol, 2.0 / std::min(t1, t2))) {
    return {};
  }
  char w[400];
  std::snprintf(w, sizeof w,
                "the flow drifted during sampling: between the halves of the period from t = %.4g the kinetic "
                "energy per grain went from %.4g to %.4g mgd and the outflow rate from %.4g to %.4g grain masses "
                "per unit time, more than steady_tol = %.3g; the uncertainties do not include this drift (a longer "
                "steady_window or a smaller steady_tol waits for a steadier flow)",
                series[first].t, m1, m2, q1, q2, pr.steady_tol);
  return w;
}

// How old the bed was when sampling began: since t = 0 and since its quantities last
// drifted beyond their tolerances (the windows of the steady test, over the whole series up
// to the steady point).
nlohmann::json Run::bed_age() const {
  using nlohmann::json;
  json a = {{"unit", "sqrt(d/g)"}, {"since_start", nullptr}, {"since_drift", nullptr}, {"drift_at", nullptr},
            {"reason", nullptr}};
  const double steady_time = steady_->steady_time();
  if (steady_time < 0) {
    a["reason"] = "the flow was not found steady: no sampling period began";
    return a;
  }
  a["since_start"] = steady_time;
  char why[256];
  if (!series_->watches_bed()) {
    a["reason"] = "protocol.watch_bed is false: the bed was not measured";
    return a;
  }
  const std::vector<steady::Quantity> bed = steady::bed_quantities(spec_.protocol);
  const double at = steady::last_drift(series_->points(), bed, steady_->per_window(), 0.0, steady_time + 0.5 * dt_,
                                       spec_.protocol.steady_tol);
  if (std::isnan(at)) {
    std::snprintf(why, sizeof why,
                  "the bed's two windows agreed at every diagnostic point up to t = %.4g: it was never seen to drift "
                  "beyond bed_z0_tol or bed_nu_tol",
                  steady_time);
    a["reason"] = why;
    return a;
  }
  a["since_drift"] = steady_time - at;
  a["drift_at"] = at;
  return a;
}

// The bed over the sampling period, on its two halves: the mean z0 and creeping-zone nu
// each within their tolerances (a half without a measured point is not compared).
std::string Run::sampling_bed_drift() const {
  const double steady_time = steady_->steady_time();
  if (steady_time < 0 || !series_->watches_bed()) return {};
  const std::vector<SeriesPoint>& series = series_->points();
  std::size_t first = 0;
  while (first < series.size() && series[first].t < steady_time - 0.5 * dt_) ++first;
  const std::size_t end = series.size();
  if (end < first + 4) return {};  // too short to split into halves of two points or more
  const std::size_t half = (end - first) / 2;
  const std::span<const SeriesPoint> halves(series.data() + (end - 2 * half), 2 * half);
  std::string out;
  for (const steady::Quantity& q : steady::bed_quantities(spec_.protocol)) {
    const steady::Comparison c = steady::compare_windows(halves, q, half, spec_.protocol.steady_tol);
    if (c.within) continue;
    char w[300];
    std::snprintf(w, sizeof w,
                  "%sthe bed drifted during sampling: between the halves of the period from t = %.4g the mean %s went "
                  "from %.4g to %.4g, more than its tolerance %.3g (protocol.bed_%s_tol)",
                  out.empty() ? "" : "; ", halves.front().t, q.name, c.first, c.second, q.floor,
                  q.value == &SeriesPoint::z0 ? "z0" : "nu");
    out += w;
  }
  return out;
}

std::vector<std::string> Run::warnings() const { return warnings_for(sim_->overlaps()); }

std::vector<std::string> Run::warnings_for(const Simulation::OverlapStats& ov) const {
  std::vector<std::string> out;
  if (ov.mean > kSoftOverlap) {
    char w[256];
    std::snprintf(w, sizeof w,
                  "mean overlap %.3g d exceeds %.2g d: k_n = %.3g is too soft for this confining pressure, so volume "
                  "fractions are biased high",
                  ov.mean, kSoftOverlap, spec_.material.kn);
    out.push_back(w);
  }
  if (std::string drift = sampling_drift(); !drift.empty()) out.push_back(std::move(drift));
  if (std::string drift = sampling_bed_drift(); !drift.empty()) out.push_back(std::move(drift));
  // the auto model's accuracy is measured at 45 to 60 deg; below, it was found off
  // (docs/speed-accuracy.md, "Where the auto model fails")
  if (spec_.numerics.model == "auto" && spec_.protocol.theta < kAutoLowestMeasuredTheta &&
      spec_.material.kn == auto_numerics(spec_.numerics.tolerance).kn) {
    char w[400];
    std::snprintf(w, sizeof w,
                  "numerics.model auto chose k_n = %.3g; its accuracy is measured at 45 to 60 deg only, and at W = 5, "
                  "35 deg it gave Q* 23 %% and V_max 33 %% above the paper's stiffness (docs/speed-accuracy.md): "
                  "re-run this angle with material.kn = 5.6e6 before trusting Q*, V_max and l here",
                  spec_.material.kn);
    out.push_back(w);
  }
  return out;
}

Progress Run::progress(double steps_per_s) const {
  const auto& pr = spec_.protocol;
  Progress p{};
  p.phase = phase_;
  p.t = sim_->time();
  p.step = sim_->step_count();
  const double t_phase0 = phase_start_step_ * dt_;
  switch (phase_) {
    case Phase::spinup: p.t_target = pr.t_start + pr.t_transient_max + pr.t_sample; break;
    case Phase::transient: p.t_target = t_phase0 + pr.t_transient_max + pr.t_sample; break;
    case Phase::sampling: p.t_target = t_phase0 + pr.t_sample; break;
    case Phase::done: p.t_target = p.t; break;
  }
  if (spec_.numerics.max_steps) {
    p.t_target = std::min(p.t_target, static_cast<double>(*spec_.numerics.max_steps) * dt_);
  }
  p.fraction = p.t_target > 0 ? std::clamp(p.t / p.t_target, 0.0, 1.0) : 1.0;
  p.steps_per_s = steps_per_s;
  p.eta_s = steps_per_s > 0 ? (p.t_target - p.t) / dt_ / steps_per_s : -1;
  if (!series_->points().empty()) {
    p.ke_per_grain = series_->points().back().ke_per_grain;
    p.q_star = series_->q_star(spec_.geometry.W);
  }
  return p;
}

// Steps from now up to the next boundary at which something may happen: the end of the
// spin-up or of sampling, a sample, the cap, a boundary an observer asked for (the energy
// guard's checks and the diagnostic points among them), and at most 64 steps (the stop flag
// and the wall clock are looked at in between); one step at a time while the stiffness
// ramps. The stretch runs in one call (one team of threads); how the steps are cut never
// changes their bits.
std::uint64_t Run::stretch(std::uint64_t cap, std::uint64_t every) const {
  const auto& pr = spec_.protocol;
  auto steps_for = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt_)); };
  const std::uint64_t now = sim_->step_count();
  std::uint64_t chunk = ramp_time_ > 0 ? 1 : 64 - (steps_run_ & 63);
  chunk = std::min(chunk, cap - now);
  if (phase_ == Phase::spinup) chunk = std::min(chunk, phase_start_step_ + steps_for(pr.t_start) - now);
  if (phase_ == Phase::sampling) {
    chunk = std::min({chunk, every - (now - phase_start_step_) % every, phase_start_step_ + steps_for(pr.t_sample) - now});
  }
  for (const auto* o : observers_) {
    const std::uint64_t at = o->next_boundary(now);
    if (at > now) chunk = std::min(chunk, at - now);
  }
  return chunk;
}

// What the protocol does at the end of a stretch: the energy guard's check, the diagnostic
// point with the health check and the steady detector's verdict, the sample. False: the
// run ends here (status_ says why).
bool Run::after_steps(std::uint64_t every) {
  const std::uint64_t step = sim_->step_count();
  const std::uint64_t in_phase = step - phase_start_step_;
  // what the judging observers report at this boundary
  struct Reports final : RunControl {
    std::optional<Status> end;
    std::string why;
    bool sampling = false;
    void finish(Status status, std::string reason) override {
      if (end) return;
      end = status;
      why = std::move(reason);
    }
    void begin_sampling() override { sampling = true; }
  } reports;
  if (guard_.due(step)) {
    guard_.check(*sim_, reports);
    if (reports.end) {
      diagnostic_ = std::move(reports.why);
      record_series();
      status_ = *reports.end;
      return false;
    }
  }
  if (series_->due(step)) {
    record_series();
    if (!health_check()) {
      status_ = Status::failed;
      return false;
    }
    if (phase_ == Phase::transient) {
      steady_->decide(*sim_, reports);
      if (reports.end) {
        status_ = *reports.end;
        enter(Phase::done);
        return false;
      }
      if (reports.sampling) enter(Phase::sampling);
    }
  }
  if (phase_ == Phase::sampling && in_phase % every == 0) {
    for (auto* o : observers_) o->on_sample(*sim_);
  }
  return true;
}

// The phases, one stretch of steps at a time. Each pass of the loop begins at a step
// boundary where the state is whole: the phase changes due there are made, then the
// observers' on_boundary is called (a checkpoint taken there continues bit for bit), then
// the stop flag is looked at.
Status Run::execute(const std::atomic<bool>* stop) {
  using clock = std::chrono::steady_clock;
  const auto& pr = spec_.protocol;
  const auto t0 = clock::now();
  auto last_report = t0;
  std::uint64_t steps_at_report = sim_->step_count();
  const std::uint64_t cap = spec_.numerics.max_steps.value_or(UINT64_MAX);
  auto steps_for = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt_)); };
  const std::uint64_t every = static_cast<std::uint64_t>(spec_.sampling.every);

  if (status_ == Status::interrupted) status_ = Status::running;
  if (sim_->step_count() == 0 && series_->points().empty()) {
    record_series();
    enter(Phase::spinup);
  }
  while (phase_ != Phase::done) {
    if (phase_ == Phase::spinup && sim_->step_count() - phase_start_step_ >= steps_for(pr.t_start)) {
      enter(Phase::transient);
      continue;
    }
    if (phase_ == Phase::sampling && sim_->step_count() - phase_start_step_ >= steps_for(pr.t_sample)) {
      status_ = Status::steady;
      enter(Phase::done);
      break;
    }
    if (sim_->step_count() >= cap) {
      status_ = Status::capped;
      break;
    }
    for (auto* o : observers_) o->on_boundary(*sim_);
    if (stop && stop->load(std::memory_order_relaxed)) {
      status_ = Status::interrupted;
      break;
    }
    if (ramp_time_ > 0) {
      const double s = sim_->time() / ramp_time_;
      if (s < 1.0) {
        sim_->set_stiffness(ramp_kn0_ * std::pow(spec_.material.kn / ramp_kn0_, s));
      } else {
        sim_->set_stiffness(spec_.material.kn);
        ramp_time_ = 0;
      }
    }
    const std::uint64_t chunk = stretch(cap, every);
    sim_->run(chunk);
    steps_run_ += chunk;
    if (!after_steps(every)) break;
    if ((steps_run_ & 63) == 0) {
      const auto now = clock::now();
      const double since = std::chrono::duration<double>(now - last_report).count();
      if (since >= progress_interval_s_) {
        const double rate = (sim_->step_count() - steps_at_report) / since;
        const Progress pg = progress(rate);
        for (auto* o : observers_) o->on_progress(pg);
        last_report = now;
        steps_at_report = sim_->step_count();
      }
    }
  }
  wall_s_ += std::chrono::duration<double>(clock::now() - t0).count();
  for (auto* o : observers_) o->on_end(status_, *sim_);
  return status_;
}

nlohmann::json Run::result() const {
  using nlohmann::json;
  json j;
  j["spec"] = to_json_value(spec_);
  j["status"] = to_string(status_);
  j["phase"] = to_string(phase_);
  const Particles& p = sim_->particles();
  j["scene"] = {{"n_mobile", p.n - p.n_frozen}, {"n_base", p.n_frozen},
                {"dt", dt_}, {"t_c", smallest_contact_duration(spec_)}};
  j["time"] = sim_->time();
  j["steps"] = sim_->step_count();
  j["steady_at"] = steady_time() >= 0 ? json(steady_time()) : json(nullptr);
  j["diagnostic"] = diagnostic_.empty() ? json(nullptr) : json(diagnostic_);
  const Simulation::OverlapStats ov = sim_->overlaps();
  j["overlap"] = {{"mean", ov.mean}, {"max", ov.max}, {"contacts", ov.contacts}};
  j["warnings"] = warnings_for(ov);
  json t = json::array(), ke = json::array(), out = json::array(), nc = json::array();
  json z0 = json::array(), nu_creep = json::array();
  const auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  for (const auto& s : series_->points()) {
    t.push_back(s.t);
    ke.push_back(s.ke_per_grain);
    out.push_back(s.outflow);
    nc.push_back(s.contacts_per_grain);
    if (series_->watches_bed()) {
      z0.push_back(finite_or_null(s.z0));
      nu_creep.push_back(finite_or_null(s.nu_creep));
    }
  }
  j["series"] = {{"t", t}, {"ke_per_grain", ke}, {"outflow_mass", out}, {"contacts_per_grain", nc}};
  if (series_->watches_bed()) {
    j["series"]["z0"] = z0;
    j["series"]["nu_creep"] = nu_creep;
  }
  j["bed_age"] = bed_age();
  const double particle_steps = static_cast<double>(steps_run_) * static_cast<double>(p.n);
  j["performance"] = {{"steps", steps_run_},
                      {"wall_s", wall_s_},
                      {"particle_steps_per_s", wall_s_ > 0 ? particle_steps / wall_s_ : 0.0},
                      {"threads", sim_->params().threads},
                      {"lanes", sim_->lanes()},
                      {"neighbour_builds", sim_->neighbours().builds}};
  const bool provisional = status_ != Status::steady;
  j.update(measure::profiles_json_value(*sampler_, spec_, provisional));
  return j;
}

}  // namespace chute
