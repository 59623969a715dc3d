// What it costs the threads of one step to meet: opening an OpenMP parallel region, an
// OpenMP barrier, and the engine's own spin barrier (core/src/spin_barrier.hpp), each in
// microseconds per use, best of five rounds. The step on two threads meets three times.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "spin_barrier.hpp"

namespace {

template <class F>
double best_us(int uses, F&& f) {
  double best = 1e300;
  for (int round = 0; round < 5; ++round) {
    const double t0 = omp_get_wtime();
    f();
    best = std::min(best, (omp_get_wtime() - t0) / uses * 1e6);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, uses = 100000;
  for (int a = 1; a + 1 < argc; a += 2) {
    if (std::strcmp(argv[a], "--threads") == 0) threads = std::atoi(argv[a + 1]);
    else if (std::strcmp(argv[a], "--uses") == 0) uses = std::atoi(argv[a + 1]);
  }
  if (threads < 2 || uses < 1) {
    std::fprintf(stderr, "usage: chute_sync_cost [--threads T>=2] [--uses N]\n");
    return 2;
  }
  omp_set_dynamic(0);
  volatile int sink = 0;
  const double region = best_us(uses, [&] {
    for (int s = 0; s < uses; ++s) {
#pragma omp parallel num_threads(threads)
      {
        if (omp_get_thread_num() == 0) sink = sink + 1;
      }
    }
  });
  const double omp_barrier = best_us(uses, [&] {
#pragma omp parallel num_threads(threads)
    for (int s = 0; s < uses; ++s) {
#pragma omp barrier
    }
  });
  chute::detail::SpinBarrier spin;
  const double spin_barrier = best_us(uses, [&] {
#pragma omp parallel num_threads(threads)
    {
      const int nth = omp_get_num_threads();
      for (int s = 0; s < uses; ++s) spin.wait(nth);
    }
  });
  std::printf("threads=%d omp_region_us=%.3f omp_barrier_us=%.3f spin_barrier_us=%.3f\n", threads, region,
              omp_barrier, spin_barrier);
  return 0;
}
