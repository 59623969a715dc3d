#include "progress_bar.hpp"

#include <cstdio>

#include "chute/engine/simulation.hpp"

namespace chute::cli {

namespace {
std::string duration(double s) {
  if (s < 0) return "--";
  char buf[32];
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t % 3600) / 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}
}  // namespace

std::string describe_time(const Progress& p) {
  char buf[128];
  const bool end_known = p.phase == Phase::sampling || p.phase == Phase::done;
  if (end_known && p.t_target > 0) {
    std::snprintf(buf, sizeof buf, "t = %.1f of %.1f", p.t, p.t_target);
  } else if (p.t_target > p.t) {
    std::snprintf(buf, sizeof buf, "t = %.1f, end unknown until steady (at most %.1f)", p.t, p.t_target);
  } else {
    std::snprintf(buf, sizeof buf, "t = %.1f, end not known yet", p.t);
  }
  return buf;
}

std::string format_progress(const Progress& p, int width) {
  const int filled = static_cast<int>(p.fraction * width + 0.5);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(static_cast<std::size_t>(width), '.');
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-9s [%s] %5.1f%%  %s  %.3g steps/s  KE=%.3g  Q*=%.3g  ETA %s",
                to_string(p.phase), bar.c_str(), 100.0 * p.fraction, describe_time(p).c_str(), p.steps_per_s,
                p.ke_per_grain, p.q_star, duration(p.eta_s).c_str());
  return buf;
}

void ProgressBar::on_progress(const Progress& p) {
  if (!enabled_) return;
  std::fprintf(stderr, "\r%s\033[K", format_progress(p).c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::on_phase(Phase p, const Simulation& sim) {
  if (!enabled_) return;
  if (drawn_) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "phase %s at t = %.2f (step %llu)\n", to_string(p), sim.time(),
               static_cast<unsigned long long>(sim.step_count()));
  drawn_ = false;
}

void ProgressBar::finish() {
  if (enabled_ && drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace chute::cli
