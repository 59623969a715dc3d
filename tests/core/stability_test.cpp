// Outcomes that are results, not errors: jammed, steady; and failures that must be loud.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "chute/run/run.hpp"
#include "chute/run/run_state.hpp"
#include "chute/spec/spec.hpp"
#include "core/scenes.hpp"

using namespace chute;

namespace {

nlohmann::json run_spec(const std::string& text, Status expect) {
  Run run(parse_spec(text));
  EXPECT_EQ(run.execute(), expect) << run.diagnostic();
  return run.result();
}

// A soft 400-grain pile at 60 degrees with its own sampling period and steady test.
std::string soft_pile_at_sixty(double t_sample, double steady_window, double steady_tol) {
  const nlohmann::json j = {{"geometry", {{"W", 5}, {"Lx", 6}, {"N", 400}}},
                            {"material", {{"kn", 2e3}}},
                            {"protocol", {{"t_start", 2}, {"theta", 60}, {"t_transient_max", 80}, {"t_sample", t_sample},
                                          {"steady_window", steady_window}, {"steady_tol", steady_tol},
                                          // the drift warning of energy and outflow alone: the bed of
                                          // this shallow pile still drifts when they pass
                                          {"watch_bed", false}}},
                            {"numerics", {{"threads", 1}}}};
  return j.dump();
}

}  // namespace

TEST(Outcome, SoftPileAtLowAngleJams) {
  const auto r = run_spec(R"({"geometry": {"W": 5, "Lx": 6, "N": 400}, "material": {"kn": 2e3},
      "protocol": {"t_start": 2, "theta": 12, "t_transient_max": 60, "t_sample": 5, "jam_ke": 1e-5},
      "numerics": {"threads": 1}})",
                          Status::jammed);
  EXPECT_EQ(r.at("status"), "jammed");
  EXPECT_LT(r.at("series").at("ke_per_grain").back().get<double>(), 1e-5);
}

TEST(Outcome, SoftPileAtSixtyDegreesReachesSteadyFlow) {
  const auto r = run_spec(soft_pile_at_sixty(2, 4, 0.1), Status::steady);
  EXPECT_GT(r.at("steady_at").get<double>(), 0.0);
  EXPECT_GT(r.at("scalars").at("Q_star").at("value").get<double>(), 0.0);
}

TEST(Outcome, TooSoftStiffnessIsWarnedAbout) {
  const auto r = run_spec(R"({"geometry": {"W": 4, "Lx": 6, "N": 600}, "material": {"kn": 800},
      "protocol": {"t_start": 1, "theta": 10, "t_transient_max": 20, "t_sample": 1, "steady_window": 10,
                   "steady_tol": 1e-3},
      "numerics": {"threads": 1}})",
                          Status::not_steady);
  ASSERT_FALSE(r.at("warnings").empty());
  EXPECT_NE(r.at("warnings")[0].get<std::string>().find("too soft"), std::string::npos);
  EXPECT_GT(r.at("overlap").at("mean").get<double>(), 0.01);
}

TEST(Outcome, StiffEnoughPileHasNoWarning) {
  const auto r = run_spec(R"({"geometry": {"W": 4, "Lx": 6, "N": 300}, "material": {"kn": 5e4},
      "protocol": {"t_start": 1, "theta": 30, "t_transient_max": 20, "t_sample": 1, "steady_window": 10},
      "numerics": {"threads": 1, "max_steps": 3000}})",
                          Status::capped);
  EXPECT_TRUE(r.at("warnings").empty());
}

// A flow declared steady by a loose test (one-unit windows, 30%) while it still slows down
// after the spin-up: the sampling period fails the same test on its halves, and the result
// says so, with the numbers.
TEST(Outcome, FlowStillSlowingDownWhenDeclaredSteadyIsWarnedAbout) {
  const auto r = run_spec(chute::testing::kDriftingSpec, Status::steady);
  ASSERT_EQ(r.at("warnings").size(), 1u);
  const std::string w = r.at("warnings")[0].get<std::string>();
  EXPECT_NE(w.find("drifted during sampling"), std::string::npos) << w;
  // the first half of the sampling period had the larger kinetic energy
  const auto& t = r.at("series").at("t");
  const auto& ke = r.at("series").at("ke_per_grain");
  const double t0 = r.at("steady_at").get<double>();
  double early = 0, late = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double tk = t[k].get<double>();
    if (tk >= t0 && tk < t0 + 5) early = std::max(early, ke[k].get<double>());
    if (tk >= t0 + 5) late = std::max(late, ke[k].get<double>());
  }
  EXPECT_GT(early, 1.3 * late);
}

// The same loose test on a flow that is steady by then: no warning.
TEST(Outcome, SteadyFlowHasNoDriftWarning) {
  const auto r = run_spec(soft_pile_at_sixty(10, 1, 0.3), Status::steady);
  EXPECT_TRUE(r.at("warnings").empty()) << r.at("warnings").dump();
}

// A state whose engine time step is beyond the stable bound (a hand-edited checkpoint,
// say) blows up geometrically; the energy guard stops the run within a few steps and
// names the cause, the step, the deepest pair and a time step to try.
TEST(Outcome, UnstableIntegrationFailsWithinAFewSteps) {
  Spec spec = parse_spec(R"({"geometry": {"W": 5, "Lx": 6, "N": 400}, "material": {"kn": 2e4},
      "protocol": {"t_start": 2, "theta": 12, "t_transient_max": 20, "t_sample": 1, "steady_window": 10},
      "numerics": {"threads": 1}})");
  spec.numerics.max_steps = static_cast<std::uint64_t>(3.0 / time_step(spec));
  chute::Run settle(spec);
  ASSERT_EQ(settle.execute(), Status::capped) << settle.diagnostic();
  RunState state = settle.export_state();
  state.engine_dt = smallest_contact_duration(spec);  // dt = t_c: beyond 2/omega0
  const std::uint64_t at = state.step;

  spec.numerics.max_steps = at + 1000;
  chute::Run run(spec);
  run.import_state(state);
  EXPECT_EQ(run.execute(), Status::failed);
  EXPECT_LE(run.simulation().step_count() - at, 30u);
  const std::string& why = run.diagnostic();
  EXPECT_NE(why.find("unstable"), std::string::npos) << why;
  EXPECT_NE(why.find("step"), std::string::npos) << why;
  EXPECT_NE(why.find("grains"), std::string::npos) << why;
  EXPECT_NE(why.find("numerics.dt_over_tc"), std::string::npos) << why;
}

// The auto numerics were checked at 45 to 60 deg and found off at 35 (docs/speed-accuracy.md):
// a run on them below 45 deg says so in its warnings; one above, or one whose stiffness the
// spec sets (explicit values win over the model), does not.
TEST(Outcome, AutoNumericsBelowTheAnglesTheyWereCheckedAtWarn) {
  const auto warned = [](double theta, const char* material) {
    Spec spec = parse_spec(std::string(R"({"geometry": {"W": 3, "N": 600}, "material": )") + material +
                           R"(, "protocol": {"theta": )" + std::to_string(theta) +
                           R"(, "t_start": 0.5, "t_transient_max": 2, "t_sample": 0.5, "steady_window": 0.5},
                               "numerics": {"model": "auto", "threads": 1, "max_steps": 200}})");
    chute::Run run(spec);
    run.execute();
    for (const std::string& w : run.warnings()) {
      if (w.find("numerics.model auto") != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(warned(35, "{}"));
  EXPECT_FALSE(warned(50, "{}"));
  EXPECT_FALSE(warned(35, R"({"kn": 2e5})"));
}
