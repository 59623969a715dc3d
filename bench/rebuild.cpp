// chute_rebuild: the cost of one neighbour-list build on the grains of a checkpoint.
//
//   chute_rebuild CKPT.h5 [--repeat R] [--threads 1,2] [--skin S] [--narrow]
//
// Builds the list R times from the checkpoint's list (springs carried over, as a run
// does) and prints the median wall time per build and per grain, the pair count and
// a digest of the list (offsets, partners and springs): two builds of the engine that
// print the same digest made the same list, bit for bit. --narrow: the one-lane search.
// For T > 1 it also prints each work partition's grains, listed pairs and pairs in contact.
#include <algorithm>
#include <bit>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "chute/engine/neighbours.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/scene/chute.hpp"

namespace {

std::uint64_t list_digest(const chute::NeighbourList& nl) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](std::uint64_t bits) {
    for (int b = 0; b < 64; b += 8) h = (h ^ ((bits >> b) & 0xff)) * 1099511628211ull;
  };
  for (auto v : nl.offset) mix(v);
  for (auto v : nl.partner) mix(v);
  for (const auto* a : {&nl.xi_x, &nl.xi_y, &nl.xi_z}) {
    for (double v : *a) mix(std::bit_cast<std::uint64_t>(v));
  }
  for (auto v : nl.part_begin) mix(v);
  for (auto v : nl.shared_rows) mix(v);
  return h;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "chute_rebuild: %s\nusage: chute_rebuild CKPT.h5 [--repeat R] [--threads 1,2] [--skin S] [--narrow]\n",
               why);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) usage("needs a checkpoint file");
  int repeat = 30;
  std::vector<int> threads{1, 2};
  double skin = -1;
  bool wide = true;
  for (int a = 2; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--narrow") {
      wide = false;
      continue;
    }
    if (a + 1 >= argc) usage("an option needs a value");
    const std::string v = argv[++a];
    if (arg == "--repeat") repeat = std::max(1, std::atoi(v.c_str()));
    else if (arg == "--skin") skin = std::atof(v.c_str());
    else if (arg == "--threads") {
      threads.clear();
      for (std::size_t p = 0; p < v.size();) {
        const std::size_t q = v.find(',', p);
        threads.push_back(std::max(1, std::atoi(v.substr(p, q - p).c_str())));
        p = q == std::string::npos ? v.size() : q + 1;
      }
    } else {
      usage("unknown option");
    }
  }
  try {
    const chute::Checkpoint cp = chute::read_checkpoint(argv[1]);
    const chute::Particles& p = cp.state.particles;
    const chute::Box box{true, cp.spec.geometry.Lx, true, 0.5 * cp.spec.geometry.W};
    if (skin < 0) skin = cp.spec.numerics.skin;
    for (int t : threads) {
      chute::NeighbourList nl;
      nl.set_wide_search(wide);
      nl.build(p, box, skin, t);  // the list the run would hold, springs cleared
      std::vector<double> s;
      for (int r = 0; r < repeat; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        nl.build(p, box, skin, t);
        s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      std::sort(s.begin(), s.end());
      const double med = s[s.size() / 2];
      std::printf("build %s threads=%d grains=%zu pairs=%zu skin=%g ms=%.3f best_ms=%.3f ns_per_grain=%.1f digest=%016llx\n",
                  wide ? "wide" : "narrow", t, p.n, nl.pairs(), skin, 1e3 * med, 1e3 * s.front(), 1e9 * med / static_cast<double>(p.n),
                  static_cast<unsigned long long>(list_digest(nl)));
      // how the work divides between the partitions: grains, listed pairs, pairs in contact
      for (std::size_t q = 0; q + 1 < nl.part_begin.size(); ++q) {
        std::size_t slots = 0, touching = 0;
        for (std::size_t i = nl.part_begin[q]; i < nl.part_begin[q + 1]; ++i) {
          for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
            const std::size_t j = nl.partner[k];
            const double dx = box.wrap_dx(p.x[j] - p.x[i]);
            const double dy = p.y[j] - p.y[i], dz = p.z[j] - p.z[i];
            const double r = p.radius[i] + p.radius[j];
            ++slots;
            if (dx * dx + dy * dy + dz * dz < r * r) ++touching;
          }
        }
        std::printf("  partition %zu of %d: grains=%zu pairs=%zu contacts=%zu shared_rows=%zu\n", q, t,
                    nl.part_begin[q + 1] - nl.part_begin[q], slots, touching,
                    nl.shared_begin.size() > q + 1 ? nl.shared_begin[q + 1] - nl.shared_begin[q] : 0);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute_rebuild: %s\n", e.what());
    return 1;
  }
  return 0;
}
