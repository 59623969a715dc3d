// What it costs the threads of one step to meet: opening an OpenMP parallel region, an
// OpenMP barrier, and the engine's own spin barrier (core/src/engine/spin_barrier.hpp), each in
// microseconds per use, best of five rounds. The step on two threads meets three times.
//
// Then what meeting costs when the machine itself is uneven: each thread streams through
// its own arrays in chunks of about a step's phase (two arrays of --mib MiB each, a quarter
// per chunk), first without meeting, then meeting at the spin barrier after every chunk.
// lockstep_loss is how much longer the meeting run took than the slower free thread;
// jitter_loss estimates the same from the free run alone (the sum over chunks of the slower
// thread's chunk time against the slower thread's total), so that the two can be compared.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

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

double now_us() {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Lockstep {
  double chunk_us, jitter_loss, lockstep_loss;
};

// two threads, `chunks` chunks each, of streaming work over `bytes` per array
Lockstep lockstep_cost(std::size_t bytes, int chunks) {
  const std::size_t n = bytes / sizeof(double);
  const std::size_t per = n / 4;
  std::vector<std::vector<double>> took(2, std::vector<double>(static_cast<std::size_t>(chunks)));
  double wall[2] = {0, 0};
  chute::detail::SpinBarrier barrier;
  for (int meet = 0; meet < 2; ++meet) {
    double slowest = 0;
#pragma omp parallel num_threads(2) reduction(max : slowest)
    {
      const int t = omp_get_thread_num();
      std::vector<double> x(n, 1.0), y(n, 2.0);
      barrier.wait(2);
      const double start = now_us();
      for (int c = 0; c < chunks; ++c) {
        const double t0 = now_us();
        const std::size_t lo = static_cast<std::size_t>(c % 4) * per;
        for (std::size_t i = lo; i < lo + per; ++i) x[i] = x[i] * 0.999999 + y[i] * 1e-6;
        if (meet) {
          barrier.wait(2);
        } else {
          took[static_cast<std::size_t>(t)][static_cast<std::size_t>(c)] = now_us() - t0;
        }
      }
      slowest = now_us() - start;
      volatile double keep = x[n / 3];
      (void)keep;
    }
    wall[meet] = slowest;
  }
  double paced = 0, sum0 = 0, sum1 = 0;
  for (std::size_t c = 0; c < static_cast<std::size_t>(chunks); ++c) {
    paced += std::max(took[0][c], took[1][c]);
    sum0 += took[0][c];
    sum1 += took[1][c];
  }
  const double slower = std::max(sum0, sum1);
  return Lockstep{slower / chunks, paced / slower - 1.0, wall[1] / wall[0] - 1.0};
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, uses = 100000;
  double mib = 2.3;  // about what each of two threads streams per phase on the dilute lattice
  for (int a = 1; a + 1 < argc; a += 2) {
    if (std::strcmp(argv[a], "--threads") == 0) threads = std::atoi(argv[a + 1]);
    else if (std::strcmp(argv[a], "--uses") == 0) uses = std::atoi(argv[a + 1]);
    else if (std::strcmp(argv[a], "--mib") == 0) mib = std::atof(argv[a + 1]);
  }
  if (threads < 2 || uses < 1 || !(mib > 0)) {
    std::fprintf(stderr, "usage: chute_sync_cost [--threads T>=2] [--uses N] [--mib M>0]\n");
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
  const Lockstep l = lockstep_cost(static_cast<std::size_t>(mib * 1048576.0), 20000);
  std::printf("threads=2 mib=%.2f chunk_us=%.1f jitter_loss=%.3f lockstep_loss=%.3f\n", mib, l.chunk_us,
              l.jitter_loss, l.lockstep_loss);
  return 0;
}
