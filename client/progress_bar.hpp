#pragma once
// One-line progress bar on stderr: phase, simulated time, percentage, steps/s, ETA.
#include <string>

#include "chute/run/run_events.hpp"

namespace chute::cli {

std::string format_progress(const Progress& p, int width = 30);
/// Simulated time and where the run ends: "t = 5.0 of 12.0" once that is known (sampling);
/// before, the end waits on the flow becoming steady, and the line says so with the bound.
std::string describe_time(const Progress& p);

class ProgressBar : public RunObserver {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled) {}
  void on_progress(const Progress& p) override;
  void on_phase(Phase p, const Simulation& sim) override;
  void finish();

 private:
  bool enabled_;
  bool drawn_ = false;
};

}  // namespace chute::cli
