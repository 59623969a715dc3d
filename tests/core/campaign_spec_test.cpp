// Campaign documents: the product of the axes, ranges, refusals naming the axis, the presets,
// and the theta_1 bisection driven by a synthetic phase oracle.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include "chute/analysis/campaign.hpp"

using namespace chute::campaign;
using nlohmann::json;

namespace {

json doc(const char* text) { return json::parse(text); }

// The field a refused campaign names, and the whole message.
std::pair<std::string, std::string> refusal(const json& d) {
  try {
    parse_campaign(d);
  } catch (const chute::SpecError& e) {
    return {e.field(), e.what()};
  }
  return {"(accepted)", ""};
}
std::string refused_field(const json& d) { return refusal(d).first; }

}  // namespace

TEST(CampaignSpec, MembersAreTheProductOfTheAxesEachAValidSpec) {
  const CampaignSpec c = parse_campaign(doc(R"({"name": "grid", "base": {"protocol": {"t_sample": 50}},
      "axes": {"geometry.W": [5, 10], "protocol.theta": [45, 50, 55], "seed": [1, 2]}})"));
  const std::vector<Member> m = expand(c);
  ASSERT_EQ(m.size(), 12u);
  std::set<std::tuple<double, double, std::uint64_t>> seen;
  for (const Member& x : m) {
    seen.insert({x.spec.geometry.W, x.spec.protocol.theta, x.spec.seed});
    EXPECT_EQ(x.spec.protocol.t_sample, 50.0);  // the base is kept
    ASSERT_EQ(x.axes.size(), 3u);
    EXPECT_EQ(x.axes[0].first, "geometry.W");
  }
  EXPECT_EQ(seen.size(), 12u);
  // the last axis varies fastest
  EXPECT_EQ(m[0].spec.seed, 1u);
  EXPECT_EQ(m[1].spec.seed, 2u);
  EXPECT_EQ(m[1].spec.protocol.theta, 45.0);
  EXPECT_EQ(m[2].spec.protocol.theta, 50.0);
}

TEST(CampaignSpec, RangesExpandInclusiveAndIntegerRangesStayIntegers) {
  const CampaignSpec c = parse_campaign(doc(R"({"name": "r",
      "axes": {"protocol.theta": {"from": 20, "to": 22, "step": 0.5}, "seed": {"from": 3, "to": 7, "step": 2}}})"));
  ASSERT_EQ(c.axes[0].values.size(), 5u);
  EXPECT_DOUBLE_EQ(c.axes[0].values[4].get<double>(), 22.0);
  EXPECT_DOUBLE_EQ(c.axes[0].values[1].get<double>(), 20.5);
  ASSERT_EQ(c.axes[1].values.size(), 3u);
  EXPECT_TRUE(c.axes[1].values[2].is_number_integer());
  EXPECT_EQ(c.axes[1].values[2].get<int>(), 7);
  EXPECT_EQ(expand(c).size(), 15u);
  // canonical form: the range written out, so the same grid written either way is one campaign
  const CampaignSpec listed = parse_campaign(doc(R"({"name": "r",
      "axes": {"protocol.theta": [20, 20.5, 21, 21.5, 22], "seed": [3, 5, 7]}})"));
  EXPECT_EQ(to_json(c), to_json(listed));
}

TEST(CampaignSpec, BadAxesAreRefusedNamingTheAxis) {
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"geometry.Width": [5]}})")), "axes.geometry.Width");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"geometry": [5]}})")), "axes.geometry");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"protocol.theta": []}})")), "axes.protocol.theta");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"geometry.W": [5, -1]}})")), "axes.geometry.W");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"protocol.theta": [45, 95]}})")), "axes.protocol.theta");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"seed": ["one"]}})")), "axes.seed");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"seed": [1, 1]}})")), "axes.seed");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"protocol.theta": {"from": 50, "to": 40, "step": 1}}})")),
            "axes.protocol.theta.to");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"protocol.theta": {"from": 40, "to": 50, "step": 0}}})")),
            "axes.protocol.theta.step");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"protocol.theta": 45}})")), "axes.protocol.theta");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {}})")), "axes");
  EXPECT_EQ(refused_field(doc(R"({"axes": {"seed": [1]}})")), "name");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "base": {"geometry": {"W": 0}}, "axes": {"seed": [1]}})")),
            "base.geometry.W");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"seed": [1]}, "bisect": {"tolerance": 0}})")),
            "bisect.tolerance");
  EXPECT_EQ(refused_field(doc(R"({"name": "x", "axes": {"seed": [1]}, "colour": 1})")), "colour");
}

TEST(CampaignSpec, APerValueValidAxisCanStillBeRefusedAsACombination) {
  // each value is valid alone on the base; W = 1.1 with polydispersity 0.2 is not (W > 1 + p)
  auto [field, what] = refusal(doc(R"({"name": "x", "base": {"geometry": {"polydispersity": 0}},
      "axes": {"geometry.W": [1.1, 10], "geometry.polydispersity": [0, 0.2]}})"));
  EXPECT_EQ(field, "axes.geometry.W");
  EXPECT_NE(what.find("geometry.polydispersity = 0.2"), std::string::npos) << what;
  // a refused field that no axis sets (Lx too short for the cut-off of p = 0.9 and skin 1)
  std::tie(field, what) = refusal(doc(R"({"name": "x", "base": {"geometry": {"Lx": 4.5}},
      "axes": {"geometry.polydispersity": [0.2, 0.9], "numerics.skin": [0.2, 1.0]}})"));
  EXPECT_EQ(field, "axes");
  EXPECT_NE(what.find("geometry.Lx"), std::string::npos) << what;
}

TEST(CampaignSpec, PaperPresetHoldsThePapersGrid) {
  for (const char* file : {"/campaigns/paper-part1.json", "/campaigns/paper-part1-auto.json"}) {
    const CampaignSpec c = load_campaign_file(std::string(CHUTE_SOURCE_DIR) + file);
    ASSERT_EQ(c.axes[0].path, "geometry.W");
    EXPECT_EQ(c.axes[0].values, (std::vector<json>{5, 10, 20, 30}));
    ASSERT_EQ(c.axes[1].path, "protocol.theta");
    EXPECT_DOUBLE_EQ(c.axes[1].values.front().get<double>(), 20.0);
    EXPECT_DOUBLE_EQ(c.axes[1].values.back().get<double>(), 70.0);
    ASSERT_TRUE(c.bisect.has_value());
    EXPECT_EQ(bisect_groups(c).size(), 4u);  // one search per W
    EXPECT_EQ(expand(c).size(), 44u);
  }
}

TEST(CampaignSpec, ValueAtReadsDottedPaths) {
  const json j = {{"geometry", {{"W", 5}}}, {"seed", 2}};
  EXPECT_EQ(value_at(j, "geometry.W"), 5);
  EXPECT_EQ(value_at(j, "seed"), 2);
  EXPECT_TRUE(value_at(j, "geometry.Lx").is_null());
}

TEST(PhaseDiagram, JobStatusesMapToThePapersFlowPhases) {
  EXPECT_EQ(phase_of_status("completed"), FlowPhase::sfd);
  EXPECT_EQ(phase_of_status("jammed"), FlowPhase::jammed);
  EXPECT_EQ(phase_of_status("not_steady"), FlowPhase::intermittent);
  EXPECT_EQ(phase_of_status("capped"), FlowPhase::unknown);
  EXPECT_EQ(phase_of_status("failed"), FlowPhase::unknown);
}

namespace {

// Runs the search to its end against an oracle: theta -> phase.
std::vector<AngleOutcome> search(std::vector<double> grid, const BisectSpec& b,
                                 const std::function<FlowPhase(double)>& oracle, BisectStep& last) {
  std::vector<AngleOutcome> out;
  for (double t : grid) out.push_back({t, oracle(t)});
  for (int guard = 0; guard < 200; ++guard) {
    last = next_angle(out, b);
    if (last.action != BisectStep::Action::run) break;
    // a pending member makes the search wait
    std::vector<AngleOutcome> pending = out;
    pending.push_back({last.theta, std::nullopt});
    EXPECT_EQ(next_angle(pending, b).action, BisectStep::Action::wait);
    out.push_back({last.theta, oracle(last.theta)});
  }
  return out;
}

}  // namespace

TEST(PhaseDiagram, BisectionBracketsTheta1WithinTheTolerance) {
  BisectSpec b;
  b.tolerance = 0.5;
  b.max_members = 30;
  for (double theta_1 : {23.7, 31.2, 44.9, 61.05}) {
    // jammed well below, intermittent in the 3 degrees below theta_1, steady above
    const auto oracle = [&](double t) {
      return t >= theta_1 ? FlowPhase::sfd : t >= theta_1 - 3 ? FlowPhase::intermittent : FlowPhase::jammed;
    };
    BisectStep last;
    const auto out = search({20, 30, 40, 50, 60, 70}, b, oracle, last);
    ASSERT_EQ(last.action, BisectStep::Action::done) << last.note;
    ASSERT_TRUE(last.bracket.closed());
    EXPECT_LT(last.bracket.lo, theta_1);
    EXPECT_GE(last.bracket.hi, theta_1);
    EXPECT_LE(last.bracket.hi - last.bracket.lo, b.tolerance);
    EXPECT_FALSE(last.bracket.non_monotonic);
    // halving a 10-degree bracket to 0.5 takes 5 angles
    EXPECT_EQ(out.size(), 6u + 5u) << theta_1;
  }
}

TEST(PhaseDiagram, BisectionTriesTheEndsOfTheRangeWhenTheBracketIsOpen) {
  BisectSpec b;  // 20..70, tolerance 1
  BisectStep last;
  // no grid: the search starts at the top of the range, then the bottom
  auto out = search({}, b, [](double t) { return t > 35 ? FlowPhase::sfd : FlowPhase::jammed; }, last);
  ASSERT_GE(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[0].theta, 70);
  EXPECT_DOUBLE_EQ(out[1].theta, 20);
  EXPECT_LT(last.bracket.lo, 35.0 + 1e-9);
  EXPECT_GT(last.bracket.hi, 35.0);
  // never steady: stops at the top with an open bracket
  out = search({40}, b, [](double) { return FlowPhase::jammed; }, last);
  EXPECT_EQ(last.action, BisectStep::Action::done);
  EXPECT_FALSE(last.bracket.closed());
  EXPECT_EQ(out.size(), 2u);
  EXPECT_NE(last.note.find("no steady flow"), std::string::npos);
  // always steady: stops at the bottom
  out = search({40}, b, [](double) { return FlowPhase::sfd; }, last);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_NE(last.note.find("below"), std::string::npos);
}

TEST(PhaseDiagram, BisectionStopsAtItsBudgetAndFlagsNonMonotonicOutcomes) {
  BisectSpec b;
  b.tolerance = 1e-3;
  b.max_members = 8;
  BisectStep last;
  const auto out = search({20, 70}, b, [](double t) { return t >= 33.3 ? FlowPhase::sfd : FlowPhase::jammed; }, last);
  EXPECT_EQ(out.size(), 8u);
  EXPECT_EQ(last.action, BisectStep::Action::done);
  EXPECT_NE(last.note.find("max_members"), std::string::npos);
  // an intermittent angle above the lowest steady one is flagged, and does not move lo
  const Theta1Bracket br = theta1_bracket({{30, FlowPhase::jammed}, {40, FlowPhase::sfd},
                                           {45, FlowPhase::intermittent}, {50, FlowPhase::sfd}});
  EXPECT_TRUE(br.non_monotonic);
  EXPECT_DOUBLE_EQ(br.lo, 30);
  EXPECT_DOUBLE_EQ(br.hi, 40);
  // unknown outcomes (capped runs) neither close nor move the bracket
  const Theta1Bracket u = theta1_bracket({{30, FlowPhase::unknown}, {40, FlowPhase::sfd}});
  EXPECT_FALSE(u.closed());
}
