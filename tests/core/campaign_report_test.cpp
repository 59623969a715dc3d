// A campaign's report from its table alone: kappa and h/lambda fitted as constants on
// synthetic members of known value, re-runs kept out of the fits and compared with their
// members, the CSV and the figures; a re-run's spec built from a member and `set`.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chute/analysis/campaign.hpp"
#include "chute/analysis/campaign_report.hpp"
#include "chute/spec/spec.hpp"

using namespace chute::analysis;
using nlohmann::json;

namespace {

// A table row of a completed member with the given scalars {name: [value, uncertainty]}.
json row(const std::string& job, double W, double theta, json scalars, const char* status = "completed") {
  json sc = json::object();
  for (const auto& [name, v] : scalars.items()) sc[name] = {{"value", v[0]}, {"uncertainty", v[1]}, {"unit", ""}};
  return {{"job", job},        {"adaptive", false}, {"W", W},          {"theta", theta},
          {"seed", 1},         {"rerun_of", nullptr}, {"set", json::object()},
          {"axes", {{"geometry.W", W}, {"protocol.theta", theta}}},
          {"status", status},  {"phase", status == std::string("completed") ? "sfd" : "jammed"},
          {"scalars", sc}};
}

json table_of(json rows) {
  return {{"campaign", "0123456789abcdef"}, {"name", "synthetic"}, {"state", "completed"},
          {"axes", {"geometry.W", "protocol.theta"}}, {"rows", rows}};
}

const json& fit(const json& fits, const std::string& name) {
  for (const json& f : fits["fits"]) {
    if (f["name"] == name) return f;
  }
  throw std::runtime_error("no fit " + name);
}

}  // namespace

TEST(CampaignReport, KappaAndHOverLambdaAreFittedAsConstantsWithinTheirUncertainty) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  json rows = json::array();
  int k = 0;
  for (double W : {5.0, 10.0, 20.0}) {
    for (double theta : {30.0, 35.0, 45.0, 50.0, 55.0, 60.0}) {
      const double h = 0.3 * W * (1 + theta / 50), lambda = h / 6.0;
      // kappa 0.4 above theta_c; below it something else, which the fit must leave out
      const double kappa = theta >= 40 ? 0.4 : 0.25;
      rows.push_back(row("m" + std::to_string(k++), W, theta,
                         {{"kappa", {kappa + 0.01 * unit(rng), 0.01}},
                          {"h", {h * (1 + 0.02 * unit(rng)), 0.02 * h}},
                          {"lambda", {lambda * (1 + 0.02 * unit(rng)), 0.02 * lambda}}}));
    }
  }
  const json fits = fits_document(table_of(rows), true);
  const json& kappa = fit(fits, "kappa_regime_II");
  ASSERT_TRUE(kappa["ok"].get<bool>()) << kappa.dump();
  const json& kc = kappa["coefficients"][0];
  EXPECT_NEAR(kc["value"].get<double>(), 0.4, 3 * kc["uncertainty"].get<double>());
  EXPECT_EQ(kc["paper"], 0.4);
  EXPECT_EQ(kappa["used"].size(), 12u);      // the 12 members at 45 deg and above
  EXPECT_EQ(kappa["excluded"].size(), 6u);   // those at 30 and 35 deg, below theta_c
  const json& s = fit(fits, "h_over_lambda");
  ASSERT_TRUE(s["ok"].get<bool>()) << s.dump();
  const json& sc = s["coefficients"][0];
  EXPECT_NEAR(sc["value"].get<double>(), 6.0, 3 * sc["uncertainty"].get<double>()) << s["points"].dump();
  EXPECT_LT(sc["uncertainty"].get<double>(), 0.1);
  EXPECT_EQ(s["used"].size(), 18u);          // both regimes
  // members scattered beyond their stated errors widen the uncertainty (Birge ratio)
  for (json& r : rows) r["scalars"]["kappa"]["uncertainty"] = 0.0001;
  const json wide = fit(fits_document(table_of(rows), true), "kappa_regime_II");
  EXPECT_GT(wide["uncertainty_scale"].get<double>(), 100.0);
  EXPECT_GT(wide["coefficients"][0]["uncertainty"].get<double>(), 0.001);
}

TEST(CampaignReport, ReRunsStayOutOfTheFitsAndAreComparedWithTheirMembers) {
  json rows = json::array();
  for (double theta : {45.0, 50.0, 55.0, 60.0}) {
    const double t = std::tan(theta * M_PI / 180);
    rows.push_back(row("w" + std::to_string(int(theta)), 10, theta, {{"l", {10 * (t - 0.32) / 0.43, 0.05}}, {"Q_star", {50.0, 1.0}}}));
  }
  json rerun = row("r50", 10, 50, {{"l", {100.0, 0.05}}, {"Q_star", {53.0, 1.0}}});  // far off: would spoil the fit
  rerun["rerun_of"] = "w50";
  rerun["set"] = {{"numerics.model", "explicit"}};
  rows.push_back(rerun);
  const json table = table_of(rows);
  EXPECT_EQ(records_from_table(table).size(), 4u);
  const json fits = fits_document(table, true);
  const json& l = fit(fits, "l_over_W_vs_tan_theta");
  ASSERT_TRUE(l["ok"].get<bool>());
  EXPECT_NEAR(l["coefficients"][0]["value"].get<double>(), 0.32, 1e-9);  // exact data: the re-run left out
  ASSERT_EQ(fits["reruns"].size(), 1u);
  const json& c = fits["reruns"][0];
  EXPECT_EQ(c["rerun_of"], "w50");
  EXPECT_EQ(c["set"]["numerics.model"], "explicit");
  EXPECT_NEAR(c["scalars"]["Q_star"]["relative_difference"].get<double>(), 0.06, 1e-12);
  EXPECT_NEAR(c["scalars"]["Q_star"]["deviation_sigma"].get<double>(), 3.0 / std::sqrt(2.0), 1e-12);
  // the CSV names the re-run's member; the page has a re-run section
  const std::string csv = table_csv(table);
  EXPECT_NE(csv.find(",rerun_of,set,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("r50,completed,sfd,10.0,50.0,w50,"), std::string::npos) << csv;
  const std::string md = report_markdown(table, fits);
  EXPECT_NE(md.find("## Re-runs at other numerics"), std::string::npos);
  EXPECT_NE(md.find("| w50 | r50 (completed) |"), std::string::npos) << md;
}

TEST(CampaignReport, EveryFigureIsDrawnAndAnUnknownOneIsNot) {
  json rows = json::array();
  for (double theta : {30.0, 45.0, 55.0}) {
    rows.push_back(row("m" + std::to_string(int(theta)), 5, theta,
                       {{"kappa", {0.4, 0.01}}, {"h", {8.0, 0.2}}, {"lambda", {1.5, 0.05}}, {"l", {7.0, 0.1}}}));
  }
  rows.push_back(row("j", 5, 20, json::object(), "jammed"));
  const json table = table_of(rows), fits = fits_document(table, true);
  for (const std::string& name : figure_names()) {
    const std::optional<std::string> svg = figure_svg(table, fits, name);
    ASSERT_TRUE(svg) << name;
    EXPECT_EQ(svg->rfind("<svg", 0), 0u) << name;
    EXPECT_NE(svg->find("</svg>"), std::string::npos) << name;
  }
  // the new panels hold one marker per steady member (plus the legend's)
  const std::string lambda = *figure_svg(table, fits, "lambda_vs_h");
  std::size_t circles = 0;
  for (std::size_t at = lambda.find("<circle"); at != std::string::npos; at = lambda.find("<circle", at + 1)) ++circles;
  EXPECT_EQ(circles, 3u + 1u);
  EXPECT_FALSE(figure_svg(table, fits, "nothing"));
}

TEST(CampaignRerun, SetGivesAnAutoMemberThePapersNumericsAndBadPathsAreNamed) {
  const chute::campaign::CampaignSpec c = chute::campaign::parse_campaign(json::parse(R"({
      "name": "r", "base": {"numerics": {"model": "auto", "threads": 1}},
      "axes": {"geometry.W": [5, 10], "protocol.theta": [45]}})"));
  const std::vector<std::pair<std::string, json>> axes = {{"geometry.W", 10}, {"protocol.theta", 45}};
  const chute::campaign::Member grid = chute::campaign::make_member(c, axes);
  EXPECT_LT(grid.spec.material.kn, 1e6);  // auto: a soft contact
  const chute::campaign::Member paper = chute::campaign::make_rerun(c, axes, {{"numerics.model", "explicit"}});
  const chute::Spec defaults;
  EXPECT_EQ(paper.spec.material.kn, defaults.material.kn);
  EXPECT_EQ(paper.spec.numerics.dt_over_tc, defaults.numerics.dt_over_tc);
  EXPECT_EQ(paper.spec.geometry.Lx, defaults.geometry.Lx);
  EXPECT_EQ(paper.spec.geometry.W, 10.0);
  EXPECT_EQ(paper.spec.protocol.theta, 45.0);
  EXPECT_EQ(paper.spec.numerics.threads, 1);
  const chute::campaign::Member stiff = chute::campaign::make_rerun(c, axes, {{"material.kn", 2e5}});
  EXPECT_EQ(stiff.spec.material.kn, 2e5);
  try {
    chute::campaign::make_rerun(c, axes, {{"material.kn", -1}});
    FAIL() << "a negative stiffness was accepted";
  } catch (const chute::SpecError& e) {
    EXPECT_EQ(e.field(), "set.material.kn");
  }
  try {
    chute::campaign::make_rerun(c, axes, {{"numerics.modle", "explicit"}});
    FAIL() << "an unknown field was accepted";
  } catch (const chute::SpecError& e) {
    EXPECT_EQ(e.field(), "set.numerics.modle");
  }
  EXPECT_THROW(chute::campaign::make_rerun(c, axes, {}), chute::SpecError);
  EXPECT_THROW(chute::campaign::make_rerun(c, axes, {{"numerics..model", "x"}}), chute::SpecError);
}
