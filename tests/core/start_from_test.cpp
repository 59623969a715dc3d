// Run::start_from: a run that begins from another run's settled state, with its
// stiffness ramped (a jump in k_n at fixed overlaps launches the bed; a ramp does not).
#include <gtest/gtest.h>

#include <memory>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "chute/run/run.hpp"
#include "chute/run/run_state.hpp"
#include "chute/spec/spec.hpp"

using namespace chute;

namespace {

// a soft pile at 12 deg, nearly at rest after 15 time units
Spec settled_spec() {
  return parse_spec(R"({"geometry": {"W": 5, "Lx": 6, "N": 400}, "material": {"kn": 2e4},
      "protocol": {"t_start": 2, "theta": 12, "t_transient_max": 100, "t_sample": 1},
      "numerics": {"threads": 1}})");
}

const RunState& settled_state() {
  static const RunState state = [] {
    Spec s = settled_spec();
    s.numerics.max_steps = static_cast<std::uint64_t>(15.0 / time_step(s));
    chute::Run run(s);
    EXPECT_EQ(run.execute(), Status::capped) << run.diagnostic();
    return run.export_state();
  }();
  return state;
}

// this spec, continued for `t` time units from the settled state, k_n ramped over `ramp`
struct Continued {
  double ke_max = 0;      // largest kinetic energy per grain in the series [mgd]
  double kn_end = 0;      // the engine's stiffness at the end
  double t_end = 0;
  Status status = Status::running;
};

Continued continue_stiffer(double kn, double ramp, double t) {
  Spec s = settled_spec();
  s.material.kn = kn;
  s.numerics.max_steps = static_cast<std::uint64_t>(t / time_step(s));
  chute::Run run(s);
  run.start_from(settled_state(), ramp);
  Continued c;
  c.status = run.execute();
  for (const auto& p : run.series()) c.ke_max = std::max(c.ke_max, p.ke_per_grain);
  c.kn_end = run.simulation().params().material.kn;
  c.t_end = run.simulation().time();
  return c;
}

// A run of `s` begun from the settled state (a stiffness ramp of one time unit), executed.
std::unique_ptr<chute::Run> executed_from_settled(const Spec& s) {
  auto run = std::make_unique<chute::Run>(s);
  run->start_from(settled_state(), 1.0);
  run->execute();
  return run;
}

}  // namespace

TEST(StartFrom, RampedStiffnessKeepsTheBedInPlaceWhereAJumpLaunchesIt) {
  double ke_settled = 0;
  for (const auto& [name, data] : settled_state().series.arrays) {
    if (name == "ke_per_grain") ke_settled = data.back();
  }
  ASSERT_GT(ke_settled, 0.0);
  const Continued ramped = continue_stiffer(2e5, 1.0, 3.0);
  const Continued jumped = continue_stiffer(2e5, 0.0, 3.0);
  EXPECT_EQ(ramped.status, Status::capped);
  // the clock restarts at 0 and the ramp ends at the spec's stiffness
  EXPECT_NEAR(ramped.t_end, 3.0, 0.01);
  EXPECT_EQ(ramped.kn_end, 2e5);
  EXPECT_EQ(jumped.kn_end, 2e5);
  // ten times the stiffness at the same overlaps stores ten times the elastic energy: a
  // jump turns it into motion, a ramp lets the overlaps shrink without stirring the bed
  EXPECT_LT(ramped.ke_max, 1.5 * ke_settled) << "ramped " << ramped.ke_max;
  EXPECT_GT(jumped.ke_max, 2.0 * ke_settled) << "jumped " << jumped.ke_max;
}

TEST(StartFrom, RefusesAStateOfOtherGrainsOrNumerics) {
  auto refusal = [](Spec s) -> std::string {
    chute::Run run(s);
    try {
      run.start_from(settled_state(), 1.0);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  Spec more = settled_spec();
  more.geometry.N = 401;
  EXPECT_NE(refusal(more).find("grains"), std::string::npos);
  Spec threads = settled_spec();
  threads.numerics.threads = 2;
  EXPECT_NE(refusal(threads).find("thread"), std::string::npos);
  // ten times softer at dt/t_c = 0.2: 0.63 t_c at the state's stiffness, unstable
  Spec coarse = settled_spec();
  coarse.material.kn = 2e2;
  coarse.numerics.dt_over_tc = 0.2;
  coarse.sampling.every = 10;  // a sample within t_sample = 1 at this dt (validate refuses none)
  EXPECT_NE(refusal(coarse).find("time step"), std::string::npos);
}

TEST(StartFrom, AnotherSkinTakesEffectAtTheFirstStep) {
  Spec s = settled_spec();
  s.numerics.skin = 0.5;
  s.numerics.max_steps = 1;
  const auto run = executed_from_settled(s);
  EXPECT_EQ(run->simulation().neighbours().skin, 0.5);
  EXPECT_EQ(run->simulation().neighbours().builds, settled_state().contacts.builds + 1);
}

TEST(StartFrom, NoCheckpointInsideTheRamp) {
  Spec s = settled_spec();
  s.material.kn = 2e5;
  s.numerics.max_steps = 10;
  const auto run = executed_from_settled(s);
  EXPECT_TRUE(run->ramping());
  EXPECT_THROW(run->export_state(), std::logic_error);
}
