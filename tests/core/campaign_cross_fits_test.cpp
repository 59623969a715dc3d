// Cross-run fits on synthetic campaigns generated from known parameters plus Gaussian noise
// of known size: the fits find the parameters within their reported uncertainties, the
// uncertainties have the coverage they claim, and members are excluded with their reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chute/analysis/cross_fits.hpp"

using namespace chute::analysis;

namespace {

constexpr double kPi = 3.14159265358979323846;
double tan_deg(double t) { return std::tan(t * kPi / 180); }

struct Synth {
  std::mt19937_64 rng{12345};
  std::vector<MemberRecord> members;
  double noise = 0.02;  // relative

  double noisy(double v, double& sigma) {
    sigma = noise * std::fabs(v);
    return v + std::normal_distribution<double>(0.0, sigma)(rng);
  }
  MemberRecord& add(double W, double theta, std::uint64_t seed, const std::string& status = "completed") {
    MemberRecord m;
    m.id = "m";
    m.id += std::to_string(members.size());
    m.W = W;
    m.theta = theta;
    m.seed = seed;
    m.status = status;
    members.push_back(m);
    return members.back();
  }
  void set(MemberRecord& m, const char* name, double truth) {
    double s = 0;
    const double v = noisy(truth, s);
    m.scalars[name] = {v, s};
  }
};

const CrossFit& find(const std::vector<CrossFit>& fits, const std::string& name) {
  for (const CrossFit& f : fits) {
    if (f.name == name) return f;
  }
  throw std::runtime_error("no fit " + name);
}

const Coefficient& coef(const CrossFit& f, const std::string& name) {
  for (const Coefficient& c : f.coefficients) {
    if (c.name == name) return c;
  }
  throw std::runtime_error("no coefficient " + name);
}

// The paper's laws: l/W and h/W from the SSH equations, Q* and V_max from Table 1.
const double kMuBl = 0.32, kMuWl = 0.43, kMuBh = 0.22, kMuWh = 0.51;
double l_over_W(double theta) { return (tan_deg(theta) - kMuBl) / kMuWl; }
double h_over_W(double theta) { return (tan_deg(theta) - kMuBh) / kMuWh; }

Synth paper_campaign(std::uint64_t rng_seed, int seeds) {
  Synth s;
  s.rng.seed(rng_seed);
  for (double W : {5.0, 10.0, 20.0, 30.0}) {
    for (double theta = 42; theta <= 70; theta += 4) {
      for (int seed = 1; seed <= seeds; ++seed) {
        MemberRecord& m = s.add(W, theta, seed);
        s.set(m, "l", l_over_W(theta) * W);
        s.set(m, "h", h_over_W(theta) * W);
      }
    }
  }
  return s;
}

}  // namespace

TEST(WeightedLeastSquares, ExactLineGivesExactParametersAndTheTextbookCovariance) {
  std::vector<std::vector<double>> rows;
  std::vector<double> y, s;
  for (double x : {0.0, 1.0, 2.0, 3.0}) {
    rows.push_back({1.0, x});
    y.push_back(2.0 - 0.5 * x);
    s.push_back(0.1);
  }
  const LinearFit f = weighted_least_squares(rows, y, s);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.p[0], 2.0, 1e-12);
  EXPECT_NEAR(f.p[1], -0.5, 1e-12);
  EXPECT_NEAR(f.chi2, 0.0, 1e-18);
  EXPECT_EQ(f.dof, 2);
  // var(slope) = sigma^2 / sum (x - mean)^2 = 0.01 / 5; var(intercept) = sigma^2 sum x^2 / (n Sxx)
  EXPECT_NEAR(f.cov[1][1], 0.01 / 5, 1e-15);
  EXPECT_NEAR(f.cov[0][0], 0.01 * 14 / (4 * 5), 1e-15);
  EXPECT_NEAR(f.cov[0][1], -0.01 * 1.5 / 5, 1e-15);
  EXPECT_DOUBLE_EQ(f.scale, 1.0);
}

TEST(WeightedLeastSquares, ScatterBeyondTheStatedErrorsWidensTheUncertainty) {
  std::vector<std::vector<double>> rows;
  std::vector<double> y, s;
  for (int i = 0; i < 8; ++i) {
    rows.push_back({1.0, double(i)});
    y.push_back(1.0 + (i % 2 ? 0.3 : -0.3));  // residuals of 0.3 against a stated 0.01
    s.push_back(0.01);
  }
  const LinearFit f = weighted_least_squares(rows, y, s);
  ASSERT_TRUE(f.ok);
  EXPECT_GT(f.scale, 100.0);
  EXPECT_NEAR(f.scale, f.chi2 / f.dof, 1e-9);
  EXPECT_GT(std::sqrt(f.cov[0][0]), 0.05);
  // one x value cannot give a slope
  const LinearFit g = weighted_least_squares({{1, 2}, {1, 2}, {1, 2}}, {1, 2, 3}, {1, 1, 1});
  EXPECT_FALSE(g.ok);
  EXPECT_NE(g.reason.find("degenerate"), std::string::npos);
}

TEST(CrossFits, FrictionCoefficientsOfBothSshLawsAreRecoveredWithinTheirUncertainty) {
  Synth s = paper_campaign(7, 1);
  // below theta_c the paper's l/W deviates from the line: these must be left out of the l fit
  for (double W : {5.0, 10.0}) {
    MemberRecord& m = s.add(W, 30, 1);
    s.set(m, "l", 3 * l_over_W(30) * W + W);
    s.set(m, "h", h_over_W(30) * W);
  }
  s.add(5, 22, 1, "jammed");
  const std::vector<CrossFit> fits = cross_fits(s.members);
  const CrossFit& l = find(fits, "l_over_W_vs_tan_theta");
  ASSERT_TRUE(l.ok) << l.reason;
  EXPECT_LT(std::fabs(coef(l, "mu_b_l").value - kMuBl), 3 * coef(l, "mu_b_l").uncertainty);
  EXPECT_LT(std::fabs(coef(l, "mu_w_l").value - kMuWl), 3 * coef(l, "mu_w_l").uncertainty);
  EXPECT_LT(coef(l, "mu_b_l").uncertainty, 0.02);  // 2 % noise on 32 points: a sharp answer
  EXPECT_EQ(coef(l, "mu_b_l").paper, 0.32);
  EXPECT_EQ(coef(l, "mu_w_l").paper, 0.43);
  EXPECT_EQ(l.used.size(), 32u);
  EXPECT_EQ(l.points.size(), 32u);
  EXPECT_EQ(l.excluded.size(), 3u);  // two below theta_c, one jammed
  ASSERT_EQ(l.covariance.size(), 2u);
  EXPECT_LT(l.covariance[0][1], 0.0);  // intercept and slope anticorrelate
  EXPECT_NEAR(l.covariance[0][1], l.covariance[1][0], 1e-15);
  bool jammed_named = false;
  for (const Exclusion& e : l.excluded) jammed_named |= e.reason.find("jammed") != std::string::npos;
  EXPECT_TRUE(jammed_named);

  const CrossFit& h = find(fits, "tan_theta_vs_h_over_W");
  ASSERT_TRUE(h.ok) << h.reason;
  EXPECT_EQ(h.used.size(), 34u);  // every steady angle
  EXPECT_LT(std::fabs(coef(h, "mu_b_h").value - kMuBh), 3 * coef(h, "mu_b_h").uncertainty);
  EXPECT_LT(std::fabs(coef(h, "mu_w_h").value - kMuWh), 3 * coef(h, "mu_w_h").uncertainty);

  const CrossFit& m = find(fits, "h_over_W_min");
  ASSERT_TRUE(m.ok);
  const double expect = (coef(l, "mu_b_l").value - coef(h, "mu_b_h").value) / coef(h, "mu_w_h").value;
  EXPECT_NEAR(m.coefficients[0].value, expect, 1e-12);
  EXPECT_LT(std::fabs(m.coefficients[0].value - (kMuBl - kMuBh) / kMuWh), 3 * m.coefficients[0].uncertainty);
  EXPECT_EQ(m.coefficients[0].paper, 0.33);
}

TEST(CrossFits, ReportedUncertaintiesHaveTheirClaimedCoverage) {
  // 300 independent synthetic campaigns: about 68 % of the fitted mu_b,l lie within one
  // reported standard error of the truth, about 95 % within two
  int within1 = 0, within2 = 0;
  const int trials = 300;
  for (int t = 0; t < trials; ++t) {
    const Synth s = paper_campaign(1000 + t, 1);
    const CrossFit f = fit_l_over_W(s.members, {});
    ASSERT_TRUE(f.ok);
    const double pull = std::fabs(f.coefficients[0].value - kMuBl) / f.coefficients[0].uncertainty;
    within1 += pull < 1;
    within2 += pull < 2;
  }
  EXPECT_GT(within1, 0.60 * trials);
  EXPECT_LT(within1, 0.78 * trials);
  EXPECT_GT(within2, 0.90 * trials);
}

TEST(CrossFits, SeedsAreMergedWithTheLargerOfPropagatedErrorAndScatter) {
  MemberRecord a{"a", 10, 50, 1, "completed", {{"l", {10.0, 0.01}}}};
  MemberRecord b{"b", 10, 50, 2, "completed", {{"l", {12.0, 0.01}}}};
  MemberRecord c{"c", 10, 55, 1, "completed", {{"l", {13.0, std::nan("")}}}};
  MemberRecord d{"d", 10, 60, 1, "completed", {{"l", {14.0, std::nan("")}}}};
  MemberRecord e{"e", 10, 60, 2, "completed", {{"l", {15.0, std::nan("")}}}};
  std::vector<Exclusion> excluded;
  const auto pts = merge_seeds({&a, &b, &c, &d, &e}, "l", excluded);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_DOUBLE_EQ(pts[0].value.value, 11.0);
  EXPECT_NEAR(pts[0].value.uncertainty, 1.0, 1e-12);  // scatter: sd / sqrt(2) = sqrt(2)/sqrt(2)
  EXPECT_EQ(pts[0].members, (std::vector<std::string>{"a", "b"}));
  EXPECT_DOUBLE_EQ(pts[1].value.value, 14.5);        // no errors: plain mean, scatter only
  EXPECT_NEAR(pts[1].value.uncertainty, 0.5, 1e-12);
  ASSERT_EQ(excluded.size(), 1u);
  EXPECT_EQ(excluded[0].member, "c");
  EXPECT_NE(excluded[0].reason.find("no uncertainty"), std::string::npos);
}

TEST(CrossFits, QuadraticFlowRateLawAndItsW52CollapseAreRecovered) {
  Synth s;
  const double A = 3.0, theta_q = 25.0;
  for (double W : {5.0, 10.0, 20.0, 30.0}) {
    for (double theta = 30; theta <= 60; theta += 5) {
      MemberRecord& m = s.add(W, theta, 1);
      const double q = A * std::pow(W, 2.5) * std::pow(tan_deg(theta) - tan_deg(theta_q), 2);
      s.set(m, "Q_star", q);
      s.set(m, "V_max", 0.7 * std::pow(W, 1.5) * (tan_deg(theta) - 0.3));
      s.set(m, "gammadot", 0.4 * std::pow(W, 0.5) * (1 + tan_deg(theta)));
    }
  }
  const std::vector<CrossFit> fits = cross_fits(s.members);
  const CrossFit& q = find(fits, "Q_star_quadratic");
  ASSERT_TRUE(q.ok) << q.reason;
  EXPECT_LT(std::fabs(coef(q, "A").value - A), 3 * coef(q, "A").uncertainty);
  EXPECT_LT(std::fabs(coef(q, "theta_q").value - theta_q), 3 * coef(q, "theta_q").uncertainty);
  EXPECT_FALSE(coef(q, "A").paper.has_value());
  for (const auto& [name, alpha] : {std::pair{"Q_star_W_exponent", 2.5}, {"V_max_W_exponent", 1.5},
                                     {"gammadot_W_exponent", 0.5}}) {
    const CrossFit& w = find(fits, name);
    ASSERT_TRUE(w.ok) << name << ": " << w.reason;
    EXPECT_LT(std::fabs(coef(w, "alpha").value - alpha), 3 * coef(w, "alpha").uncertainty) << name;
    EXPECT_LT(coef(w, "alpha").uncertainty, 0.05) << name;
    EXPECT_EQ(coef(w, "alpha").paper, alpha);
    EXPECT_EQ(w.used.size(), 28u);
  }
}

TEST(CrossFits, Table1ExponentsAreFittedPerRegime) {
  Synth s;
  s.noise = 0.03;
  for (double W : {5.0, 10.0, 20.0, 30.0}) {
    for (double theta = 22; theta <= 68; theta += 3) {
      MemberRecord& m = s.add(W, theta, 1);
      const double hw = 0.3 + 0.05 * (theta - 20) * (1 + 0.02 * W);  // h/W varies apart from W
      const bool two = theta >= 40;
      m.scalars["h"] = {hw * W, 0.01 * hw * W};
      s.set(m, "Q_star", 0.8 * std::pow(W, 2.5) * std::pow(hw, two ? 2.0 : 3.5));
      s.set(m, "V_max", 1.1 * std::pow(W, 1.5) * std::pow(hw, two ? 1.0 : 2.5));
    }
  }
  const std::vector<CrossFit> fits = cross_fits(s.members);
  struct Want {
    const char* fit;
    double a, b;
  };
  for (const Want& w : {Want{"Q_star_power_law_regime_I", 2.5, 3.5}, Want{"Q_star_power_law_regime_II", 2.5, 2.0},
                        Want{"V_max_power_law_regime_I", 1.5, 2.5}, Want{"V_max_power_law_regime_II", 1.5, 1.0}}) {
    const CrossFit& f = find(fits, w.fit);
    ASSERT_TRUE(f.ok) << w.fit << ": " << f.reason;
    EXPECT_LT(std::fabs(coef(f, "a").value - w.a), 3 * coef(f, "a").uncertainty) << w.fit;
    EXPECT_LT(std::fabs(coef(f, "b").value - w.b), 3 * coef(f, "b").uncertainty) << w.fit;
    EXPECT_EQ(coef(f, "a").paper, w.a);
    EXPECT_EQ(coef(f, "b").paper, w.b);
    for (const Exclusion& e : f.excluded) EXPECT_NE(e.reason.find("regime"), std::string::npos) << e.reason;
  }
  // V_max/W^3/2 against Q*/W^5/2: exponent b_V/b_Q, 5/7 in regime I and 1/2 in regime II
  const CrossFit& v1 = find(fits, "V_max_vs_Q_star_regime_I");
  ASSERT_TRUE(v1.ok) << v1.reason;
  EXPECT_LT(std::fabs(coef(v1, "b").value - 5.0 / 7.0), 3 * coef(v1, "b").uncertainty);
  const CrossFit& v2 = find(fits, "V_max_vs_Q_star_regime_II");
  ASSERT_TRUE(v2.ok) << v2.reason;
  EXPECT_LT(std::fabs(coef(v2, "b").value - 0.5), 3 * coef(v2, "b").uncertainty);
}

TEST(CrossFits, Theta1OfWIsBracketedFromThePhases) {
  std::vector<MemberRecord> m = {
      {"a", 5, 30, 1, "jammed", {}},     {"b", 5, 35, 1, "not_steady", {}}, {"c", 5, 40, 1, "completed", {}},
      {"d", 10, 25, 1, "jammed", {}},    {"e", 10, 30, 1, "completed", {}}, {"f", 20, 25, 1, "completed", {}},
      {"g", 10, 27, 1, "capped", {}},
  };
  const CrossFit f = theta_1_of_W(m);
  ASSERT_TRUE(f.ok) << f.reason;
  ASSERT_EQ(f.coefficients.size(), 3u);
  EXPECT_DOUBLE_EQ(f.coefficients[0].value, 37.5);  // W = 5: between intermittent 35 and steady 40
  EXPECT_DOUBLE_EQ(f.coefficients[0].uncertainty, 2.5);
  EXPECT_DOUBLE_EQ(f.coefficients[1].value, 27.5);
  EXPECT_TRUE(std::isnan(f.coefficients[2].value));  // W = 20: steady at its only angle
  EXPECT_NE(f.coefficients[2].paper_note.find("steady at every angle"), std::string::npos);
  ASSERT_EQ(f.excluded.size(), 1u);
  EXPECT_EQ(f.excluded[0].member, "g");
}

TEST(CrossFits, TooFewMembersGiveAReasonNotANumber) {
  const std::vector<MemberRecord> one = {{"a", 10, 50, 1, "completed", {{"l", {10, 0.1}}, {"h", {9, 0.1}}}}};
  for (const CrossFit& f : cross_fits(one)) {
    if (f.ok) continue;
    EXPECT_FALSE(f.reason.empty()) << f.name;
    for (const Coefficient& c : f.coefficients) EXPECT_TRUE(std::isnan(c.value)) << f.name << " " << c.name;
  }
  EXPECT_FALSE(find(cross_fits(one), "l_over_W_vs_tan_theta").ok);
}
