// Spec parsing and validation: each bad input is refused with its field and reason.
#include <gtest/gtest.h>

#include <string>

#include "chute/engine/material.hpp"
#include "chute/spec/spec.hpp"
#include "chute/spec/spec_json.hpp"

using namespace chute;

namespace {

// Returns the field named by the SpecError, or "" when the spec was accepted.
std::string refused_field(const std::string& json, std::string* reason = nullptr) {
  try {
    parse_spec(json);
  } catch (const SpecError& e) {
    if (reason) *reason = e.reason();
    return e.field();
  }
  return "";
}

// A refusal of the whole table: each spec names its field, with a reason that mentions `says`.
struct Refusal {
  const char* json;
  const char* field;
  const char* says;
};
template <std::size_t N>
void expect_refusals(const Refusal (&cases)[N]) {
  for (const Refusal& c : cases) {
    std::string reason;
    EXPECT_EQ(refused_field(c.json, &reason), c.field) << c.json;
    EXPECT_NE(reason.find(c.says), std::string::npos) << c.json << ": " << reason;
  }
}

}  // namespace

TEST(Spec, EmptySpecTakesThePaperDefaults) {
  const Spec s = parse_spec("{}");
  EXPECT_EQ(s.geometry.W, 10.0);
  EXPECT_EQ(s.geometry.Lx, 25.3);
  EXPECT_EQ(s.material.kn, 5.6e6);
  EXPECT_NEAR(s.material.kt_over_kn, 2.0 / 7.0, 1e-15);
  EXPECT_EQ(s.material.en, 0.88);
  EXPECT_EQ(s.protocol.theta_start, 70.0);
  EXPECT_EQ(s.numerics.dt_over_tc, 0.05);
  // a bed about 40 d deep at nu = 0.6
  const double depth = grain_count(s) * (kPi / 6.0 * 1.04) / (0.6 * 10.0 * 25.3);
  EXPECT_NEAR(depth, 40.0, 0.5);
}

TEST(Spec, CanonicalJsonRoundTrips) {
  const Spec s = parse_spec(R"({"name":"x","geometry":{"W":5},"numerics":{"max_steps":100}})");
  const Spec t = parse_spec(spec_to_json(s));
  EXPECT_EQ(spec_to_json(s), spec_to_json(t));
  EXPECT_EQ(t.geometry.W, 5.0);
  EXPECT_EQ(*t.numerics.max_steps, 100u);
}

TEST(Spec, RefusesEachImpossibleValueNamingTheField) {
  struct Case { const char* json; const char* field; };
  const Case cases[] = {
      {R"({"geometry":{"W":1.1}})", "geometry.W"},                 // W <= 2 max radius
      {R"({"geometry":{"W":-3}})", "geometry.W"},
      {R"({"protocol":{"theta":0}})", "protocol.theta"},
      {R"({"protocol":{"theta":90}})", "protocol.theta"},
      {R"({"protocol":{"theta_start":120}})", "protocol.theta_start"},
      {R"({"material":{"en":0}})", "material.en"},
      {R"({"material":{"en":1.2}})", "material.en"},
      {R"({"material":{"mu_gg":-0.1}})", "material.mu_gg"},
      {R"({"material":{"mu_gw":-1}})", "material.mu_gw"},
      {R"({"material":{"kn":0}})", "material.kn"},
      {R"({"geometry":{"N":10}})", "geometry.N"},                  // too small to cover the base
      {R"({"geometry":{"N":2000000000}})", "geometry.N"},          // would not fit in memory
      {R"({"numerics":{"dt_over_tc":0.7}})", "numerics.dt_over_tc"},  // beyond Verlet's bound
      {R"({"numerics":{"threads":-1}})", "numerics.threads"},
      {R"({"geometry":{"Lx":2}})", "geometry.Lx"},
      {R"({"sampling":{"every":0}})", "sampling.every"},
  };
  for (const Case& c : cases) {
    std::string reason;
    EXPECT_EQ(refused_field(c.json, &reason), c.field) << c.json;
    EXPECT_FALSE(reason.empty()) << c.json;
  }
}

TEST(Spec, RefusesUnknownFieldsAndWrongTypes) {
  EXPECT_EQ(refused_field(R"({"geometry":{"w":5}})"), "geometry.w");
  EXPECT_EQ(refused_field(R"({"colour":"red"})"), "colour");
  EXPECT_EQ(refused_field(R"({"geometry":{"W":"wide"}})"), "geometry.W");
  EXPECT_EQ(refused_field(R"({"geometry":{"N":12.5}})"), "geometry.N");
  EXPECT_EQ(refused_field(R"({"seed":-4})"), "seed");
  EXPECT_EQ(refused_field(R"({"material":[1,2]})"), "material");
  EXPECT_EQ(refused_field(R"([1,2,3])"), "spec");
  EXPECT_EQ(refused_field(R"({"geometry":)"), "spec");  // malformed JSON
}

TEST(Spec, StabilityBoundIsThatOfADenseBed) {
  // a pair: dt < 2/omega0 with t_c = pi / (omega0 sqrt(1 - zeta^2)); a dense bed: 1/sqrt(2) of it
  const double zeta = damping_ratio(0.88);
  EXPECT_NEAR(verlet_stability_limit(0.88), 2.0 * std::sqrt(1 - zeta * zeta) / kPi, 1e-15);
  EXPECT_NEAR(dense_stability_limit(0.88), std::sqrt(2.0) * std::sqrt(1 - zeta * zeta) / kPi, 1e-15);
  EXPECT_EQ(refused_field(R"({"numerics":{"dt_over_tc":0.44}})"), "");
  EXPECT_EQ(refused_field(R"({"numerics":{"dt_over_tc":0.46}})"), "numerics.dt_over_tc");
  EXPECT_EQ(refused_field(R"({"numerics":{"dt_over_tc":0.6}})"), "numerics.dt_over_tc");
}

TEST(Spec, AutoModelFillsOnlyWhatTheSpecLeavesOut) {
  const AutoNumerics a = auto_numerics(0.05);
  const Spec s = parse_spec(R"({"numerics": {"model": "auto"}})");
  EXPECT_EQ(s.material.kn, a.kn);
  EXPECT_EQ(s.numerics.dt_over_tc, a.dt_over_tc);
  EXPECT_EQ(s.geometry.Lx, a.Lx(s.geometry.W));
  EXPECT_EQ(s.numerics.skin, a.skin);
  EXPECT_LE(a.tolerance_met, 0.05);
  EXPECT_GT(a.speedup, 1.0);  // the default tolerance buys a cheaper model than the paper's
  // explicit values always win
  const Spec e = parse_spec(R"({"material": {"kn": 3e6}, "geometry": {"Lx": 12}, "numerics": {"model": "auto"}})");
  EXPECT_EQ(e.material.kn, 3e6);
  EXPECT_EQ(e.geometry.Lx, 12.0);
  EXPECT_EQ(e.numerics.dt_over_tc, a.dt_over_tc);
  const Spec narrow = parse_spec(R"({"geometry": {"W": 5}, "numerics": {"model": "auto"}})");
  EXPECT_EQ(narrow.geometry.Lx, 10.0);  // 2 W, the shortest length the sweep measured free
  // a tolerance no measured cheap point meets: the paper's settings
  const Spec tight = parse_spec(R"({"numerics": {"model": "auto", "tolerance": 1e-4}})");
  EXPECT_EQ(tight.material.kn, 5.6e6);
  EXPECT_EQ(tight.numerics.dt_over_tc, 0.05);
  EXPECT_EQ(tight.geometry.Lx, 25.3);
  // the canonical form holds the chosen values, so it parses back to the same spec
  const Spec back = parse_spec(spec_to_json(s));
  EXPECT_EQ(spec_to_json(back), spec_to_json(s));
  // explicit model: the paper's defaults untouched
  const Spec plain = parse_spec("{}");
  EXPECT_EQ(plain.numerics.model, "explicit");
  EXPECT_EQ(plain.material.kn, 5.6e6);
}

TEST(Spec, BaseDefaultsToThePouredOneAndIsValidated) {
  EXPECT_EQ(parse_spec("{}").geometry.base, "poured");
  EXPECT_EQ(parse_spec(R"({"geometry": {"base": "lattice"}})").geometry.base, "lattice");
  EXPECT_EQ(refused_field(R"({"geometry": {"base": "random"}})"), "geometry.base");
  EXPECT_EQ(refused_field(R"({"geometry": {"base": 1}})"), "geometry.base");
}

TEST(Spec, LatticeBaseKeepsTheCanonicalTextOfSpecsWrittenBeforeTheField) {
  // the canonical form leaves a lattice base out (the text, hence the hash and job id, of
  // every spec stored before geometry.base existed) and writes a poured one
  const Spec lattice = parse_spec(R"({"geometry": {"W": 5, "base": "lattice"}})");
  const std::string text = spec_to_json(lattice);
  EXPECT_EQ(text.find("\"base\""), std::string::npos) << text;
  EXPECT_EQ(parse_stored_spec(text).geometry.base, "lattice");
  EXPECT_EQ(spec_to_json(parse_stored_spec(text)), text) << "a stored lattice spec round-trips";
  const Spec poured = parse_spec(R"({"geometry": {"W": 5}})");
  const std::string ptext = spec_to_json(poured);
  EXPECT_NE(ptext.find("\"base\":\"poured\""), std::string::npos) << ptext;
  EXPECT_NE(ptext, text) << "the two bases are two jobs";
  EXPECT_EQ(parse_spec(ptext).geometry.base, "poured");
  EXPECT_EQ(parse_stored_spec(ptext).geometry.base, "poured");
}

TEST(Spec, BedWatchIsOnForATypedSpecAndItsTolerancesAreValidated) {
  const Spec s = parse_spec("{}");
  EXPECT_TRUE(s.protocol.watch_bed);
  EXPECT_DOUBLE_EQ(s.protocol.bed_z0_tol, 0.25);
  EXPECT_DOUBLE_EQ(s.protocol.bed_nu_tol, 0.005);
  EXPECT_FALSE(parse_spec(R"({"protocol": {"watch_bed": false}})").protocol.watch_bed);
  const Refusal cases[] = {
      {R"({"protocol": {"watch_bed": 1}})", "protocol.watch_bed", "true or false"},
      {R"({"protocol": {"bed_z0_tol": 0}})", "protocol.bed_z0_tol", "(0, 100]"},
      {R"({"protocol": {"bed_z0_tol": -1}})", "protocol.bed_z0_tol", "drift of z0"},
      {R"({"protocol": {"bed_nu_tol": 0}})", "protocol.bed_nu_tol", "(0, 1)"},
      {R"({"protocol": {"bed_nu_tol": 1}})", "protocol.bed_nu_tol", "volume fraction"},
      {R"({"protocol": {"bed_nu_tol": "small"}})", "protocol.bed_nu_tol", "number"},
  };
  expect_refusals(cases);
}

TEST(Spec, SpecsStoredBeforeTheBedWatchKeepTheirTextAndTheirTest) {
  // a spec without the watch has the canonical text it had before the field existed, and
  // reads back without it; a watched one writes it with its tolerances
  const Spec off = parse_spec(R"({"geometry": {"W": 5}, "protocol": {"watch_bed": false}})");
  const std::string text = spec_to_json(off);
  EXPECT_EQ(text.find("watch_bed"), std::string::npos) << text;
  EXPECT_EQ(text.find("bed_z0_tol"), std::string::npos) << text;
  EXPECT_FALSE(parse_stored_spec(text).protocol.watch_bed);
  EXPECT_EQ(spec_to_json(parse_stored_spec(text)), text);
  const Spec on = parse_spec(R"({"geometry": {"W": 5}, "protocol": {"bed_z0_tol": 0.5}})");
  const std::string wtext = spec_to_json(on);
  EXPECT_NE(wtext.find("\"watch_bed\":true"), std::string::npos) << wtext;
  EXPECT_NE(wtext.find("\"bed_z0_tol\":0.5"), std::string::npos) << wtext;
  EXPECT_NE(wtext, text) << "watched and unwatched are two jobs";
  EXPECT_TRUE(parse_stored_spec(wtext).protocol.watch_bed);
  EXPECT_DOUBLE_EQ(parse_stored_spec(wtext).protocol.bed_z0_tol, 0.5);
}

TEST(Spec, AutoModelOptionsAreValidated) {
  EXPECT_EQ(refused_field(R"({"numerics": {"model": "fast"}})"), "numerics.model");
  EXPECT_EQ(refused_field(R"({"numerics": {"model": 3}})"), "numerics.model");
  EXPECT_EQ(refused_field(R"({"numerics": {"model": "auto", "tolerance": 0}})"), "numerics.tolerance");
  EXPECT_EQ(refused_field(R"({"numerics": {"model": "auto", "tolerance": 1.5}})"), "numerics.tolerance");
}

TEST(Spec, OutOfRangeIntegersAreRefusedWithTheValueAsSent) {
  const Refusal cases[] = {
      {R"({"numerics":{"threads":4294967297}})", "numerics.threads", "4294967297"},
      {R"({"checkpoint":{"keep":4294967299}})", "checkpoint.keep", "4294967299"},
      {R"({"sampling":{"every":4294967297}})", "sampling.every", "4294967297"},
      {R"({"numerics":{"threads":-2147483649}})", "numerics.threads", "-2147483649"},
      {R"({"seed":18446744073709551616})", "seed", "18446744073709551616"},  // 2^64: a double, exactly
      {R"({"numerics":{"max_steps":-1}})", "numerics.max_steps", "-1"},
      {R"({"geometry":{"N":9223372036854775808}})", "geometry.N", "9223372036854775808"},
  };
  expect_refusals(cases);
  // the wrapped values are not what the message reports
  std::string reason;
  refused_field(R"({"numerics":{"threads":4294967297}})", &reason);
  EXPECT_EQ(reason.find("got 1,"), std::string::npos) << reason;
  EXPECT_EQ(reason.find("got 1 "), std::string::npos) << reason;
  // the largest seed is a seed
  EXPECT_EQ(parse_spec(R"({"seed":18446744073709551615})").seed, 18446744073709551615ull);
}

TEST(Spec, NumberOverflowIsRefusedNamingTheField) {
  std::string reason;
  EXPECT_EQ(refused_field(R"({"material":{"kn":1e309}})", &reason), "material.kn");
  EXPECT_NE(reason.find("1e309"), std::string::npos) << reason;
  EXPECT_EQ(refused_field(R"({"geometry":{"W":5,"Lx":-1e999}})"), "geometry.Lx");
  EXPECT_EQ(refused_field(R"({"name":"x","seed":1e400})"), "seed");
  // the daemon parses the body itself: the same reader names the field there
  try {
    parse_spec_document(R"({"protocol":{"theta":45,"t_sample":[1,2e400]}})");
    ADD_FAILURE() << "accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "protocol.t_sample[1]");
  }
  // malformed JSON stays a parse error of the whole document
  EXPECT_EQ(refused_field(R"({"material":{"kn":1e30)"), "spec");
}

TEST(Spec, SpecsThatCanNeverReachTheirGoalAreRefused) {
  const Refusal cases[] = {
      // two steady windows of 20 do not fit in a transient of 15: never judged steady
      {R"({"protocol":{"t_transient_max":15}})", "protocol.t_transient_max", "steady"},
      {R"({"protocol":{"t_transient_max":0}})", "protocol.t_transient_max", "steady"},
      // one time step longer than the whole run
      {R"({"material":{"kn":1e-300}})", "material.kn", "time step"},
      // a spin-up shorter than one step
      {R"({"material":{"kn":1},"protocol":{"t_start":0.05}})", "material.kn", "t_start"},
      // no sample within the sampling period
      {R"({"protocol":{"t_sample":1},"sampling":{"every":100000}})", "sampling.every", "t_sample"},
      {R"({"protocol":{"t_sample":0}})", "protocol.t_sample", "sample"},
      // steady windows shorter than the spacing of the points the test compares
      {R"({"protocol":{"steady_window":0.1}})", "protocol.steady_window", "diagnostic"},
      // slabs as thick as the bed: no profile to fit
      {R"({"sampling":{"dz":20}})", "sampling.dz", "bed"},
  };
  expect_refusals(cases);
  // just enough: two windows exactly, a bed of over 5 slabs
  EXPECT_EQ(refused_field(R"({"protocol":{"t_transient_max":40}})"), "");
  EXPECT_EQ(refused_field(R"({"sampling":{"dz":7.5}})"), "");
  EXPECT_EQ(refused_field(R"({"protocol":{"t_transient_max":1,"steady_window":0.5}})"), "");
}

TEST(Spec, NameHasALengthLimitAndNoControlCharacters) {
  EXPECT_EQ(refused_field(R"({"name":")" + std::string(128, 'a') + R"("})"), "");
  std::string reason;
  EXPECT_EQ(refused_field(R"({"name":")" + std::string(129, 'a') + R"("})", &reason), "name");
  EXPECT_NE(reason.find("128"), std::string::npos) << reason;
  EXPECT_EQ(refused_field(R"({"name":""})"), "name");
  EXPECT_EQ(refused_field(R"({"name":"a\nb"})"), "name");
}
