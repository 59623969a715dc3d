#pragma once
// Internal to chute_core: the barrier the threads of one step meet at.
//
// OpenMP's own barrier costs about 1.1–1.6 us on this project's 2-core VMs, and opening a
// parallel region about 2.2–3.3 us (bench/sync_cost.cpp), against a step of about 80 us on
// two threads in the dilute chute: Simulation::run keeps one region for many steps, whose
// threads meet here instead (0.07–0.24 us). The waiting thread spins, pausing; after a while it yields its core
// at every turn, so that an oversubscribed machine (more runnable threads than cores) makes
// progress.
#include <atomic>
#include <thread>

namespace chute::detail {

class SpinBarrier {
 public:
  /// Waits until `team` threads, every thread of the team passing the same count, have
  /// arrived. What a thread wrote before it arrived is visible to every thread after.
  void wait(int team) {
    const unsigned gen = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == team) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.store(gen + 1, std::memory_order_release);
      return;
    }
    for (unsigned spins = 0; generation_.load(std::memory_order_acquire) == gen; ++spins) {
      if (spins < kSpinsBeforeYield) {
        pause();
      } else {
        std::this_thread::yield();
      }
    }
  }

 private:
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  static constexpr unsigned kSpinsBeforeYield = 1u << 16;
  alignas(64) std::atomic<int> arrived_{0};
  alignas(64) std::atomic<unsigned> generation_{0};
};

}  // namespace chute::detail
