#pragma once
// Small job specs and a polling wait, shared by the job service tests.
#include <chrono>
#include <cstdint>
#include <functional>
#include <thread>

#include "chute/spec/spec.hpp"

namespace chute::test {

/// A few thousand steps of 150 grains on one thread: well under a second.
inline chute::Spec tiny(std::uint64_t seed = 1, std::uint64_t max_steps = 1500) {
  chute::Spec s = chute::parse_spec(R"({"geometry":{"W":3,"Lx":6,"N":150},"material":{"kn":1e4},
    "protocol":{"t_start":1,"t_transient_max":2,"t_sample":1,"steady_window":0.5},"numerics":{"threads":1}})");
  s.seed = seed;
  s.numerics.max_steps = max_steps;
  return s;
}

/// Runs for minutes unless cancelled.
inline chute::Spec endless(std::uint64_t seed = 1) {
  chute::Spec s = tiny(seed, 50000000);
  s.protocol.t_transient_max = 40000;
  s.protocol.t_sample = 40000;
  return s;
}

/// Polls until done() or the timeout; true when done.
inline bool wait_for(const std::function<bool()>& done, double seconds = 30) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

}  // namespace chute::test
