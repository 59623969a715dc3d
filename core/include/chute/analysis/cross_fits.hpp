#pragma once
// Cross-run fits: the paper's laws over the members of a campaign (sections 3 and 4 of
// confined-granular-surface-flows-part1). Pure functions on member records; each fit
// reports its parameters with uncertainties and covariance, residuals, the members it used
// and why the others were left out, and the paper's value beside each fitted one.
//
// Estimator. Weighted linear least squares, weights 1/sigma^2, sigma the member's
// uncertainty (the block standard error of its result). Members that differ only in the
// seed are merged first into one point: the weighted mean, with the larger of the
// propagated error and the standard error of the seed scatter. The parameter covariance is
// (X^T W X)^-1, scaled by chi^2/dof when that exceeds 1 (the Birge ratio: scatter beyond the
// stated errors widens the uncertainties, scatter within them never narrows them).
// Derived coefficients (mu = 1/slope, ...) carry first-order propagated covariance.
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace chute::analysis {

/// One measured number of a member: NaN when it is missing.
struct Measured {
  double value = std::numeric_limits<double>::quiet_NaN();
  double uncertainty = std::numeric_limits<double>::quiet_NaN();
};

/// What the fits need of one campaign member.
struct MemberRecord {
  std::string id;                          ///< job id
  double W = 0;                            ///< [d]
  double theta = 0;                        ///< [deg]
  std::uint64_t seed = 1;
  std::string status;                      ///< job status: completed, jammed, not_steady, ...
  std::map<std::string, Measured> scalars; ///< by the result document's names (Q_star, l, h, ...)
};

/// The result of a weighted linear least-squares fit y = X p.
struct LinearFit {
  bool ok = false;
  std::string reason;
  std::vector<double> p;                   ///< parameters
  std::vector<std::vector<double>> cov;    ///< their covariance, scaled (see above)
  std::vector<double> residuals;           ///< y - X p, per point
  double chi2 = 0;
  int dof = 0;
  double scale = 1;                        ///< the factor applied to the covariance, >= 1
};
/// rows: the design matrix, one row per point; sigma > 0 per point.
LinearFit weighted_least_squares(const std::vector<std::vector<double>>& rows, const std::vector<double>& y,
                                 const std::vector<double>& sigma);

struct Coefficient {
  std::string name;
  double value = std::numeric_limits<double>::quiet_NaN();
  double uncertainty = std::numeric_limits<double>::quiet_NaN();
  std::optional<double> paper;             ///< the paper's value, where it states one
  std::string paper_note;                  ///< where the paper gives it, or why it gives none
};

struct Residual {
  std::vector<std::string> members;        ///< the members merged into this point
  double x = 0, y = 0, sigma = 0, fitted = 0;
};

struct Exclusion {
  std::string member;
  std::string reason;
};

struct CrossFit {
  std::string name;                        ///< stable key, e.g. "l_over_W_vs_tan_theta"
  std::string law;                         ///< the fitted law, in words and symbols
  std::string x_label, y_label;            ///< of the residual points (for figures)
  bool ok = false;
  std::string reason;                      ///< why it could not be fitted
  std::vector<Coefficient> coefficients;
  std::vector<std::vector<double>> covariance;  ///< of the coefficients, in their order
  double chi2 = 0;
  int dof = 0;
  double scale = 1;
  std::vector<Residual> points;
  std::vector<std::string> used;
  std::vector<Exclusion> excluded;
};

struct CrossFitOptions {
  double theta_c = 40.0;  ///< [deg]: regime I below, II at and above (the paper's theta_c ~ 40)
};

/// One point per (W, theta): members that differ in the seed merged (see above).
struct MergedPoint {
  double W = 0, theta = 0;
  std::vector<std::string> members;
  Measured value;
};
/// Merges the finite values of `get` over seeds; members without a finite value or (for a
/// single seed) without an uncertainty are excluded with the reason.
std::vector<MergedPoint> merge_seeds(const std::vector<const MemberRecord*>& members, const std::string& scalar,
                                     std::vector<Exclusion>& excluded);

/// Every cross-run fit of the paper that the members allow (each present, ok or with its
/// reason): l/W vs tan theta above theta_c (mu_b,l, mu_w,l), h/W vs tan theta (mu_b,h,
/// mu_w,h), (h/W)_min, the quadratic Q* law with the (W/d)^5/2 collapse, the W exponents of
/// Q*, V_max and gamma-dot, the regime I and II exponents of Table 1, kappa above theta_c,
/// the slope of h against lambda, and theta_1(W).
std::vector<CrossFit> cross_fits(const std::vector<MemberRecord>& members, const CrossFitOptions& options = {});

// The individual fits (cross_fits calls them).
CrossFit fit_l_over_W(const std::vector<MemberRecord>& members, const CrossFitOptions& o);
CrossFit fit_h_over_W(const std::vector<MemberRecord>& members, const CrossFitOptions& o);
/// (h/W)_min = (mu_b,l - mu_b,h)/mu_w,h, from the two fits above (taken as independent).
CrossFit derive_h_over_W_min(const CrossFit& l_fit, const CrossFit& h_fit);
CrossFit fit_q_star_quadratic(const std::vector<MemberRecord>& members, const CrossFitOptions& o);
/// ln y = c_theta + alpha ln W, one intercept per angle, alpha shared: y in {Q_star, V_max, gammadot}.
CrossFit fit_w_exponent(const std::vector<MemberRecord>& members, const std::string& scalar, double paper_alpha);
/// ln y = c + a ln W + b ln x in one regime (Table 1): y, x scalar names or the built-ins
/// "h_over_W", "V_max_over_W32", "Q_star_over_W52".
CrossFit fit_power_law(const std::vector<MemberRecord>& members, const std::string& name, const std::string& y,
                       const std::string& x, bool regime_two, std::optional<double> paper_a, std::optional<double> paper_b,
                       bool fit_W, const CrossFitOptions& o);
/// A constant y over the steady members at theta >= theta_min (seeds merged): the weighted
/// mean, with chi^2/dof saying whether the members are consistent with one value. y is a
/// scalar name or a built-in (as for fit_power_law, and "h_over_lambda").
CrossFit fit_constant(const std::vector<MemberRecord>& members, const std::string& name, const std::string& law,
                      const std::string& scalar, const std::string& coefficient, std::optional<double> paper,
                      const std::string& note, double theta_min);
/// theta_1 per W: the bracket between the highest angle without steady flow and the lowest with it.
CrossFit theta_1_of_W(const std::vector<MemberRecord>& members);

}  // namespace chute::analysis
