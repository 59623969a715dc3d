// The chute scene and a short run of the protocol: grains stay inside.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "chute/run/run.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"

using namespace chute;

TEST(ChuteScene, InitialPackingHasNoOverlapsAndRespectsTheWalls) {
  const Spec spec = parse_spec(R"({"geometry": {"W": 5, "Lx": 10, "N": 1500}})");
  const ChuteScene s = build_chute(spec);
  const Particles& p = s.particles;
  ASSERT_EQ(p.n - p.n_frozen, 1500u);
  ASSERT_EQ(static_cast<std::int64_t>(p.n_frozen), base_grain_count(spec));
  for (std::size_t i = 0; i < p.n; ++i) {
    EXPECT_GE(p.radius[i], 0.4);
    EXPECT_LE(p.radius[i], 0.6);
    EXPECT_LE(std::fabs(p.y[i]) + p.radius[i], 2.5 + 1e-12);
    EXPECT_GE(p.x[i], 0.0);
    EXPECT_LT(p.x[i], 10.0);
    if (i < p.n_frozen) {
      EXPECT_DOUBLE_EQ(p.z[i], p.radius[i]);  // glued on z = 0
    }
  }
  double min_gap = 1e9;
  for (std::size_t i = p.n_frozen; i < p.n; ++i)
    for (std::size_t j = 0; j < p.n; ++j) {
      if (j == i) continue;
      const double dx = s.box.wrap_dx(p.x[i] - p.x[j]), dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      min_gap = std::min(min_gap, std::sqrt(dx * dx + dy * dy + dz * dz) - p.radius[i] - p.radius[j]);
    }
  EXPECT_GT(min_gap, 0.0) << "the initial packing must be dilute";
  // velocities uniform in +-sqrt(2 g R)
  for (std::size_t i = p.n_frozen; i < p.n; ++i) EXPECT_LE(std::fabs(p.vz[i]), 1.0);
}

TEST(ChuteScene, ShortRunKeepsEveryGrainInsideTheWallsAndAboveTheBase) {
  const Spec spec = parse_spec(R"({"geometry": {"W": 4, "Lx": 8, "N": 500}, "material": {"kn": 2e4},
      "protocol": {"t_start": 3, "theta": 40, "t_transient_max": 3, "t_sample": 1, "steady_window": 1.5},
      "numerics": {"threads": 2}})");
  chute::Run run(spec);
  const Particles& p0 = run.simulation().particles();
  const std::size_t n0 = p0.n;
  double mass0 = 0;
  for (double m : p0.mass) mass0 += m;
  run.execute();
  const Particles& p = run.simulation().particles();
  ASSERT_EQ(p.n, n0);
  double mass = 0;
  for (double m : p.mass) mass += m;
  EXPECT_DOUBLE_EQ(mass, mass0);
  const double overlap_allowed = 0.05;  // soft springs: a few percent of d at most
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    ASSERT_LE(std::fabs(p.y[i]), 2.0 - p.radius[i] + overlap_allowed) << "grain " << i;
    ASSERT_GT(p.z[i], 0.0) << "grain " << i << " fell through the base";
    ASSERT_TRUE(std::isfinite(p.x[i] + p.vx[i] + p.wx[i]));
  }
  EXPECT_GT(run.simulation().outflow_mass(), 0.0) << "at 70 degrees the pile flows downstream";
  const auto result = run.result();
  EXPECT_EQ(result.at("spec").at("geometry").at("N"), 500);
  EXPECT_GT(result.at("performance").at("particle_steps_per_s").get<double>(), 0.0);
}

TEST(ChuteScene, BaseHasNoHoleTheSmallestGrainCanFallThrough) {
  // A grain falling through the base has to cross the level z = 1/2 of the base grains'
  // centres (they sit at z = R in [0.4, 0.6]); with its centre there at (x, y) it overlaps a
  // base grain of radius R at horizontal distance h if h^2 < (r + R)^2 - (1/2 - R)^2. If every
  // (x, y) (at least r from the walls) is blocked so for the smallest radius r, nothing falls
  // through.
  for (const char* base : {"lattice", "poured"}) {
    for (const char* geometry : {R"("W": 5, "Lx": 10, "N": 600)", R"("W": 4, "Lx": 8, "N": 600)",
                                 R"("W": 2.5, "Lx": 6, "N": 300)", R"("W": 10, "Lx": 25.3, "N": 2000)"}) {
      const std::string json = std::string(R"({"geometry": {)") + geometry + R"(, "base": ")" + base + "\"}}";
      const Spec spec = parse_spec(json);
      const ChuteScene s = build_chute(spec);
      const Particles& p = s.particles;
      const double r = 0.5 * (1.0 - spec.geometry.polydispersity);
      const double hw = 0.5 * spec.geometry.W;
      int open_points = 0;
      for (double x = 0; x < spec.geometry.Lx; x += 0.02) {
        for (double y = -hw + r; y <= hw - r; y += 0.02) {
          bool blocked = false;
          for (std::size_t i = 0; i < p.n_frozen && !blocked; ++i) {
            const double dx = s.box.wrap_dx(x - p.x[i]), dy = y - p.y[i];
            const double reach = r + p.radius[i], lift = 0.5 - p.radius[i];
            blocked = dx * dx + dy * dy < reach * reach - lift * lift;
          }
          open_points += !blocked;
        }
      }
      EXPECT_EQ(open_points, 0) << json;
    }
  }
}

TEST(ChuteScene, PouredBaseIsARandomMonolayerOnTheFloorFixedByTheSeed) {
  const Spec spec = parse_spec(R"({"seed": 3, "geometry": {"W": 5, "Lx": 10, "N": 600}})");
  ASSERT_EQ(spec.geometry.base, "poured");
  const ChuteScene a = build_chute(spec), b = build_chute(spec);
  const PouredBase fresh = pour_base(spec.geometry, spec.seed);  // not from the cache
  const Particles& p = a.particles;
  ASSERT_EQ(p.n_frozen, fresh.grains.size());
  EXPECT_EQ(static_cast<std::int64_t>(p.n_frozen), fresh.rained + fresh.fillers);
  EXPECT_GT(fresh.drops, fresh.rained) << "some grains land on others and are not glued";
  for (std::size_t i = 0; i < p.n_frozen; ++i) {
    EXPECT_EQ(p.x[i], fresh.grains[i].x);
    EXPECT_EQ(p.y[i], fresh.grains[i].y);
    EXPECT_EQ(p.x[i], b.particles.x[i]);
    EXPECT_EQ(p.z[i], p.radius[i]) << "every base grain touches z = 0";
    EXPECT_GE(p.radius[i], 0.4);
    EXPECT_LE(p.radius[i], 0.6);
    EXPECT_LE(std::fabs(p.y[i]) + p.radius[i], 2.5 + 1e-12);
  }
  // rained grains lie side by side on the floor without overlapping; only gap fillers may
  std::size_t overlapping = 0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(fresh.rained); ++i)
    for (std::size_t j = i + 1; j < static_cast<std::size_t>(fresh.rained); ++j) {
      const double dx = a.box.wrap_dx(p.x[i] - p.x[j]), dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      const double reach = p.radius[i] + p.radius[j];
      overlapping += dx * dx + dy * dy + dz * dz < reach * reach * (1 - 1e-9);
    }
  EXPECT_EQ(overlapping, 0u);
  EXPECT_LT(fresh.fillers, fresh.rained / 5) << "the rain covers most of the floor";
  // no lattice: the x positions are not on a grid of spacing Lx / columns
  const double sx = spec.geometry.Lx / base_columns(spec.geometry);
  int on_grid = 0;
  for (std::size_t i = 0; i < p.n_frozen; ++i) {
    const double u = p.x[i] / (0.5 * sx);
    on_grid += std::fabs(u - std::round(u)) < 0.3 / sx;
  }
  EXPECT_LT(on_grid, static_cast<int>(0.8 * static_cast<double>(p.n_frozen)));
  // another seed pours another base
  const Spec other = parse_spec(R"({"seed": 4, "geometry": {"W": 5, "Lx": 10, "N": 600}})");
  EXPECT_NE(build_chute(other).particles.x[0], p.x[0]);
  EXPECT_EQ(build_chute(spec).particles.vx[p.n - 1], p.vx[p.n - 1]);
}

// Run::execute advances the engine many steps per call (one team of threads each): every
// check still falls on its own step. Samples come every `sampling.every` steps of the sampling
// phase, diagnostic points every diag_interval, the phase changes on the step t_start ends,
// on one thread and on two.
TEST(ChuteScene, ProtocolChecksFallOnTheirStepsWhileStepsRunInTeams) {
  struct Record : RunObserver {
    std::vector<std::pair<Phase, std::uint64_t>> phases;
    std::vector<std::uint64_t> samples;
    std::vector<double> series_t;
    void on_phase(Phase ph, const Simulation& s) override { phases.emplace_back(ph, s.step_count()); }
    void on_sample(const Simulation& s) override { samples.push_back(s.step_count()); }
    void on_series(const SeriesPoint& p) override { series_t.push_back(p.t); }
  };
  std::vector<std::uint64_t> samples_one_thread;
  for (int threads : {1, 2}) {
    const Spec spec = parse_spec(R"({"seed": 5, "geometry": {"W": 4, "Lx": 6, "N": 200},
        "material": {"kn": 1e4},
        "protocol": {"theta_start": 60, "t_start": 2, "theta": 45, "t_transient_max": 4,
                     "t_sample": 3, "steady_window": 1, "steady_tol": 0.99,
                     "bed_z0_tol": 100, "bed_nu_tol": 0.99},
        "numerics": {"dt_over_tc": 0.1, "threads": )" + std::to_string(threads) + R"(},
        "sampling": {"every": 7}})");
    chute::Run run(spec);
    Record rec;
    run.add_observer(&rec);
    ASSERT_EQ(run.execute(), Status::steady);
    const auto steps_for = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / run.dt())); };
    std::uint64_t sampling_start = 0;
    bool saw_transient = false;
    for (const auto& [ph, step] : rec.phases) {
      if (ph == Phase::transient) {
        saw_transient = true;
        EXPECT_EQ(step, steps_for(2.0));
      }
      if (ph == Phase::sampling) sampling_start = step;
    }
    ASSERT_TRUE(saw_transient);
    ASSERT_GT(sampling_start, steps_for(2.0));
    ASSERT_EQ(rec.samples.size(), steps_for(3.0) / 7) << threads << " thread(s)";
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      EXPECT_EQ(rec.samples[k], sampling_start + 7 * (k + 1));
    }
    const std::uint64_t diag = steps_for(run.diag_interval());
    ASSERT_GT(rec.series_t.size(), 5u);
    for (double t : rec.series_t) EXPECT_EQ(steps_for(t) % diag, 0u) << "t = " << t;
    if (threads == 1) samples_one_thread = rec.samples;
    else EXPECT_EQ(rec.samples, samples_one_thread);
  }
}
