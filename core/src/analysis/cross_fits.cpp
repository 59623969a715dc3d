#include "chute/analysis/cross_fits.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "chute/analysis/campaign.hpp"

namespace chute::analysis {

namespace {

constexpr double kPi = 3.14159265358979323846;
const double kNaNd = std::numeric_limits<double>::quiet_NaN();

double tan_deg(double theta) { return std::tan(theta * kPi / 180.0); }
double atan_deg(double t) { return std::atan(t) * 180.0 / kPi; }

std::string num(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

// A member's number by name: the result's scalars, or one of the derived quantities.
Measured measured(const MemberRecord& m, const std::string& name) {
  const auto get = [&](const char* k) {
    auto it = m.scalars.find(k);
    return it == m.scalars.end() ? Measured{} : it->second;
  };
  const auto scaled = [](Measured v, double f) { return Measured{v.value * f, v.uncertainty * f}; };
  if (name == "h_over_W") return scaled(get("h"), 1.0 / m.W);
  if (name == "l_over_W") {
    const Measured direct = get("l_over_W");
    return direct.value == direct.value ? direct : scaled(get("l"), 1.0 / m.W);
  }
  if (name == "V_max_over_W32") return scaled(get("V_max"), std::pow(m.W, -1.5));
  if (name == "Q_star_over_W52") return scaled(get("Q_star"), std::pow(m.W, -2.5));
  if (name == "h_over_lambda") {  // the two taken as independent
    const Measured h = get("h"), lambda = get("lambda");
    const double r = h.value / lambda.value;
    return {r, std::fabs(r) * std::hypot(h.uncertainty / h.value, lambda.uncertainty / lambda.value)};
  }
  return get(name.c_str());
}

// Members in a steady flow; the others are excluded with their status.
std::vector<const MemberRecord*> steady(const std::vector<MemberRecord>& members, std::vector<Exclusion>& excluded) {
  std::vector<const MemberRecord*> out;
  for (const MemberRecord& m : members) {
    if (m.status == "completed") {
      out.push_back(&m);
    } else {
      excluded.push_back({m.id, "status " + (m.status.empty() ? std::string("unknown") : m.status) +
                                    ": not a steady fully developed flow"});
    }
  }
  return out;
}

// The steady members at theta >= theta_min; the others are excluded with the reason.
std::vector<const MemberRecord*> steady_from(const std::vector<MemberRecord>& members, double theta_min,
                                             std::vector<Exclusion>& excluded) {
  std::vector<const MemberRecord*> use;
  for (const MemberRecord* m : steady(members, excluded)) {
    if (m->theta < theta_min) {
      excluded.push_back({m->id, "theta = " + num(m->theta) + " is below theta_c = " + num(theta_min)});
    } else {
      use.push_back(m);
    }
  }
  return use;
}

std::vector<std::vector<double>> propagate(const std::vector<std::vector<double>>& J,
                                           const std::vector<std::vector<double>>& C) {
  const std::size_t n = J.size(), p = C.size();
  std::vector<std::vector<double>> out(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t a = 0; a < p; ++a)
        for (std::size_t b = 0; b < p; ++b) out[i][j] += J[i][a] * C[a][b] * J[j][b];
  return out;
}

void take_fit(CrossFit& f, const LinearFit& lf) {
  f.chi2 = lf.chi2;
  f.dof = lf.dof;
  f.scale = lf.scale;
}

// y = a + b x over merged points; fills points and used; returns the linear fit.
LinearFit straight_line(CrossFit& f, const std::vector<MergedPoint>& pts, const std::vector<double>& x,
                        const std::vector<double>& y, const std::vector<double>& sigma) {
  std::vector<std::vector<double>> rows;
  for (double xi : x) rows.push_back({1.0, xi});
  const LinearFit lf = weighted_least_squares(rows, y, sigma);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    f.points.push_back({pts[i].members, x[i], y[i], sigma[i], lf.ok ? y[i] - lf.residuals[i] : kNaNd});
    for (const std::string& id : pts[i].members) f.used.push_back(id);
  }
  take_fit(f, lf);
  return lf;
}

// Whether a straight-line fit succeeded with a positive slope; else f.reason says why
// (`why` with % replaced by the slope).
bool rising(CrossFit& f, const LinearFit& lf, const std::string& why) {
  if (!lf.ok) {
    f.reason = lf.reason;
    return false;
  }
  if (lf.p[1] > 0) return true;
  f.reason = why.substr(0, why.find('%')) + num(lf.p[1]) + why.substr(why.find('%') + 1);
  return false;
}

// l/W or h/W = (tan theta - mu_b)/mu_w: the line y = a + b tan theta gives mu_w = 1/b, mu_b = -a/b.
CrossFit friction_fit(const std::vector<MemberRecord>& members, const std::string& scalar, double theta_min,
                      const char* name, const char* law, const char* b_name, const char* w_name, double b_paper,
                      double w_paper, const char* note) {
  CrossFit f;
  f.name = name;
  f.law = law;
  f.x_label = "tan theta";
  f.y_label = scalar == "h_over_W" ? "h/W" : "l/W";
  const std::vector<MergedPoint> pts = merge_seeds(steady_from(members, theta_min, f.excluded), scalar, f.excluded);
  std::vector<double> x, y, s;
  for (const MergedPoint& p : pts) {
    x.push_back(tan_deg(p.theta));
    y.push_back(p.value.value);
    s.push_back(p.value.uncertainty);
  }
  const LinearFit lf = straight_line(f, pts, x, y, s);
  f.coefficients = {{b_name, kNaNd, kNaNd, b_paper, note}, {w_name, kNaNd, kNaNd, w_paper, note}};
  if (!rising(f, lf, "the fitted slope is not positive (%): no friction coefficients")) return f;
  const double a = lf.p[0], b = lf.p[1];
  const std::vector<std::vector<double>> J = {{-1.0 / b, a / (b * b)}, {0.0, -1.0 / (b * b)}};
  f.covariance = propagate(J, lf.cov);
  f.coefficients[0].value = -a / b;
  f.coefficients[1].value = 1.0 / b;
  for (int k = 0; k < 2; ++k) f.coefficients[k].uncertainty = std::sqrt(f.covariance[k][k]);
  f.ok = true;
  return f;
}

}  // namespace

LinearFit weighted_least_squares(const std::vector<std::vector<double>>& rows, const std::vector<double>& y,
                                 const std::vector<double>& sigma) {
  LinearFit out;
  const std::size_t n = rows.size();
  const std::size_t p = n ? rows[0].size() : 0;
  if (n == 0 || p == 0) {
    out.reason = "no points to fit";
    return out;
  }
  if (n < p) {
    out.reason = std::to_string(n) + " points for " + std::to_string(p) + " parameters";
    return out;
  }
  Eigen::MatrixXd X(n, p);
  Eigen::VectorXd Y(n), w(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(sigma[i] > 0) || !std::isfinite(sigma[i]) || !std::isfinite(y[i])) {
      out.reason = "point " + std::to_string(i) + " has no finite value and positive uncertainty";
      return out;
    }
    for (std::size_t j = 0; j < p; ++j) X(i, j) = rows[i][j];
    Y(i) = y[i];
    w(i) = 1.0 / (sigma[i] * sigma[i]);
  }
  const Eigen::MatrixXd A = X.transpose() * w.asDiagonal() * X;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const auto& sv = svd.singularValues();
  if (sv(sv.size() - 1) <= 1e-12 * sv(0)) {
    out.reason = "the points do not determine the parameters (degenerate design, e.g. one x value)";
    return out;
  }
  const Eigen::MatrixXd C = A.inverse();
  const Eigen::VectorXd P = C * (X.transpose() * w.asDiagonal() * Y);
  const Eigen::VectorXd R = Y - X * P;
  out.chi2 = R.dot(w.asDiagonal() * R);
  out.dof = static_cast<int>(n - p);
  out.scale = out.dof > 0 ? std::max(1.0, out.chi2 / out.dof) : 1.0;
  out.p.assign(P.data(), P.data() + p);
  out.residuals.assign(R.data(), R.data() + n);
  out.cov.assign(p, std::vector<double>(p));
  for (std::size_t i = 0; i < p; ++i)
    for (std::size_t j = 0; j < p; ++j) out.cov[i][j] = C(i, j) * out.scale;
  out.ok = true;
  return out;
}

std::vector<MergedPoint> merge_seeds(const std::vector<const MemberRecord*>& members, const std::string& scalar,
                                     std::vector<Exclusion>& excluded) {
  std::map<std::pair<long long, long long>, std::vector<const MemberRecord*>> groups;
  for (const MemberRecord* m : members) {
    const Measured v = measured(*m, scalar);
    if (!std::isfinite(v.value)) {
      excluded.push_back({m->id, "no " + scalar});
      continue;
    }
    groups[{std::llround(m->W * 1e6), std::llround(m->theta * 1e6)}].push_back(m);
  }
  std::vector<MergedPoint> out;
  for (const auto& [key, ms] : groups) {
    MergedPoint p{ms[0]->W, ms[0]->theta, {}, {}};
    std::vector<double> v, s;
    for (const MemberRecord* m : ms) {
      const Measured x = measured(*m, scalar);
      v.push_back(x.value);
      s.push_back(x.uncertainty);
      p.members.push_back(m->id);
    }
    const bool all_sigma = std::all_of(s.begin(), s.end(), [](double e) { return e > 0 && std::isfinite(e); });
    if (v.size() == 1) {
      if (!all_sigma) {
        excluded.push_back({ms[0]->id, "no uncertainty for " + scalar + " (and no other seed to give a scatter)"});
        continue;
      }
      p.value = {v[0], s[0]};
    } else {
      double sw = 0, swv = 0, mean = 0;
      for (std::size_t k = 0; k < v.size(); ++k) {
        mean += v[k] / v.size();
        if (all_sigma) {
          sw += 1 / (s[k] * s[k]);
          swv += v[k] / (s[k] * s[k]);
        }
      }
      double ss = 0;
      for (double x : v) ss += (x - mean) * (x - mean);
      const double scatter = std::sqrt(ss / (v.size() * (v.size() - 1.0)));
      const double propagated = all_sigma ? 1 / std::sqrt(sw) : 0.0;
      p.value = {all_sigma ? swv / sw : mean, std::max(scatter, propagated)};
      if (!(p.value.uncertainty > 0)) {
        for (const MemberRecord* m : ms) excluded.push_back({m->id, "seeds agree exactly and carry no uncertainty"});
        continue;
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

CrossFit fit_l_over_W(const std::vector<MemberRecord>& members, const CrossFitOptions& o) {
  return friction_fit(members, "l_over_W", o.theta_c, "l_over_W_vs_tan_theta",
                      "l/W = (tan theta - mu_b,l)/mu_w,l for theta >= theta_c (eq. 4.2)", "mu_b_l", "mu_w_l", 0.32, 0.43,
                      "eq. 4.2, fit above theta = 40 deg over W/d = 5, 10, 20, 30");
}

CrossFit fit_h_over_W(const std::vector<MemberRecord>& members, const CrossFitOptions&) {
  return friction_fit(members, "h_over_W", -1.0, "tan_theta_vs_h_over_W",
                      "tan theta = mu_b,h + mu_w,h h/W over every angle (eq. 1.1, fig. 9a)", "mu_b_h", "mu_w_h", 0.22,
                      0.51, "fig. 9a and section 4.2");
}

CrossFit derive_h_over_W_min(const CrossFit& l_fit, const CrossFit& h_fit) {
  CrossFit f;
  f.name = "h_over_W_min";
  f.law = "(h/W)_min = (mu_b,l - mu_b,h)/mu_w,h: h/W where l/W -> 0 (section 4.2)";
  f.coefficients = {{"h_over_W_min", kNaNd, kNaNd, 0.33,
                     "the paper states 0.33; its own rounded coefficients give (0.32 - 0.22)/0.51 = 0.20"}};
  if (!l_fit.ok || !h_fit.ok) {
    f.reason = "needs both the l/W and the h/W fit";
    return f;
  }
  const double bl = l_fit.coefficients[0].value, bh = h_fit.coefficients[0].value, wh = h_fit.coefficients[1].value;
  const double v = (bl - bh) / wh;
  // independent fits: var = var(bl)/wh^2 + [d/d(bh, wh)] C_h [..]^T
  const std::vector<double> g = {-1.0 / wh, -(bl - bh) / (wh * wh)};
  double var = l_fit.covariance[0][0] / (wh * wh);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) var += g[i] * h_fit.covariance[i][j] * g[j];
  f.coefficients[0].value = v;
  f.coefficients[0].uncertainty = std::sqrt(var);
  f.covariance = {{var}};
  f.used = l_fit.used;
  for (const std::string& id : h_fit.used) {
    if (std::find(f.used.begin(), f.used.end(), id) == f.used.end()) f.used.push_back(id);
  }
  f.ok = true;
  return f;
}

CrossFit fit_q_star_quadratic(const std::vector<MemberRecord>& members, const CrossFitOptions&) {
  CrossFit f;
  f.name = "Q_star_quadratic";
  f.law = "Q*/(W/d)^5/2 = A (tan theta - tan theta_q)^2 (fig. 4b), fitted as sqrt(Q*/(W/d)^5/2) against tan theta";
  f.x_label = "tan theta";
  f.y_label = "sqrt(Q* / (W/d)^5/2)";
  std::vector<const MemberRecord*> use;
  for (const MemberRecord* m : steady(members, f.excluded)) {
    if (!(measured(*m, "Q_star").value > 0)) {
      f.excluded.push_back({m->id, "Q* is not positive"});
    } else {
      use.push_back(m);
    }
  }
  const std::vector<MergedPoint> pts = merge_seeds(use, "Q_star_over_W52", f.excluded);
  std::vector<double> x, y, s;
  for (const MergedPoint& p : pts) {
    x.push_back(tan_deg(p.theta));
    y.push_back(std::sqrt(p.value.value));
    s.push_back(p.value.uncertainty / (2 * std::sqrt(p.value.value)));
  }
  const LinearFit lf = straight_line(f, pts, x, y, s);
  f.coefficients = {{"A", kNaNd, kNaNd, std::nullopt, "the paper gives the quadratic form, not its coefficient"},
                    {"theta_q", kNaNd, kNaNd, std::nullopt,
                     "the paper writes the law with tan theta_1; compare with theta_1(W) [deg]"}};
  if (!rising(f, lf, "sqrt(Q*) does not grow with tan theta (slope %)")) return f;
  const double a = lf.p[0], b = lf.p[1];
  const double t = -a / b;
  const double dtheta = 180.0 / kPi / (1 + t * t);  // d theta_q / d tan theta_q [deg]
  const std::vector<std::vector<double>> J = {{0.0, 2 * b}, {-dtheta / b, dtheta * a / (b * b)}};
  f.covariance = propagate(J, lf.cov);
  f.coefficients[0].value = b * b;
  f.coefficients[1].value = atan_deg(t);
  for (int k = 0; k < 2; ++k) f.coefficients[k].uncertainty = std::sqrt(f.covariance[k][k]);
  f.ok = true;
  return f;
}

CrossFit fit_w_exponent(const std::vector<MemberRecord>& members, const std::string& scalar, double paper_alpha) {
  CrossFit f;
  f.name = scalar + "_W_exponent";
  f.law = "ln " + scalar + " = c(theta) + alpha ln(W/d): one intercept per angle, alpha shared";
  f.x_label = "W/d";
  f.y_label = scalar;
  std::vector<const MemberRecord*> use;
  for (const MemberRecord* m : steady(members, f.excluded)) {
    if (!(measured(*m, scalar).value > 0)) {
      f.excluded.push_back({m->id, scalar + " is not positive"});
    } else {
      use.push_back(m);
    }
  }
  const std::vector<MergedPoint> all = merge_seeds(use, scalar, f.excluded);
  std::map<long long, std::set<long long>> widths;  // angle -> widths
  for (const MergedPoint& p : all) widths[std::llround(p.theta * 1e6)].insert(std::llround(p.W * 1e6));
  std::vector<MergedPoint> pts;
  std::vector<long long> angles;
  for (const MergedPoint& p : all) {
    const long long key = std::llround(p.theta * 1e6);
    if (widths[key].size() < 2) {
      for (const std::string& id : p.members) f.excluded.push_back({id, "the only W at theta = " + num(p.theta)});
      continue;
    }
    pts.push_back(p);
    if (std::find(angles.begin(), angles.end(), key) == angles.end()) angles.push_back(key);
  }
  std::vector<std::vector<double>> rows;
  std::vector<double> y, s;
  for (const MergedPoint& p : pts) {
    std::vector<double> row(angles.size() + 1, 0.0);
    row[std::find(angles.begin(), angles.end(), std::llround(p.theta * 1e6)) - angles.begin()] = 1.0;
    row.back() = std::log(p.W);
    rows.push_back(row);
    y.push_back(std::log(p.value.value));
    s.push_back(p.value.uncertainty / p.value.value);
  }
  f.coefficients = {{"alpha", kNaNd, kNaNd, paper_alpha, "section 4.2 and Table 1 (after Jop et al. 2005)"}};
  const LinearFit lf = weighted_least_squares(rows, y, s);
  take_fit(f, lf);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    f.points.push_back({pts[i].members, pts[i].W, pts[i].value.value, pts[i].value.uncertainty,
                        lf.ok ? std::exp(y[i] - lf.residuals[i]) : kNaNd});
    for (const std::string& id : pts[i].members) f.used.push_back(id);
  }
  if (!lf.ok) {
    f.reason = pts.empty() ? "no angle has two widths" : lf.reason;
    return f;
  }
  f.coefficients[0].value = lf.p.back();
  f.coefficients[0].uncertainty = std::sqrt(lf.cov.back().back());
  f.covariance = {{lf.cov.back().back()}};
  f.ok = true;
  return f;
}

CrossFit fit_power_law(const std::vector<MemberRecord>& members, const std::string& name, const std::string& yname,
                       const std::string& xname, bool regime_two, std::optional<double> paper_a,
                       std::optional<double> paper_b, bool fit_W, const CrossFitOptions& o) {
  CrossFit f;
  f.name = name;
  f.law = "ln " + yname + " = c" + (fit_W ? " + a ln(W/d)" : "") + " + b ln " + xname + " in regime " +
          (regime_two ? "II (theta >= theta_c)" : "I (theta < theta_c)") + "; the error of " + xname +
          " is not propagated";
  f.x_label = xname;
  f.y_label = yname;
  std::vector<const MemberRecord*> use;
  for (const MemberRecord* m : steady(members, f.excluded)) {
    const bool two = m->theta >= o.theta_c;
    if (two != regime_two) {
      f.excluded.push_back({m->id, std::string("in regime ") + (two ? "II" : "I")});
    } else if (!(measured(*m, yname).value > 0) || !(measured(*m, xname).value > 0)) {
      f.excluded.push_back({m->id, yname + " or " + xname + " is not positive"});
    } else {
      use.push_back(m);
    }
  }
  std::vector<Exclusion> ignored;  // x is merged only for its value; its exclusions repeat y's
  const std::vector<MergedPoint> py = merge_seeds(use, yname, f.excluded);
  const std::vector<MergedPoint> px = merge_seeds(use, xname, ignored);
  std::set<long long> widths;
  for (const MergedPoint& p : py) widths.insert(std::llround(p.W * 1e6));
  const bool with_W = fit_W && widths.size() >= 2;
  std::vector<std::vector<double>> rows;
  std::vector<double> y, s, x;
  std::vector<const MergedPoint*> pts;
  for (const MergedPoint& p : py) {
    auto it = std::find_if(px.begin(), px.end(), [&](const MergedPoint& q) { return q.W == p.W && q.theta == p.theta; });
    if (it == px.end()) continue;
    std::vector<double> row = {1.0};
    if (with_W) row.push_back(std::log(p.W));
    row.push_back(std::log(it->value.value));
    rows.push_back(row);
    x.push_back(it->value.value);
    y.push_back(std::log(p.value.value));
    s.push_back(p.value.uncertainty / p.value.value);
    pts.push_back(&p);
  }
  f.coefficients.push_back({"a", kNaNd, kNaNd, paper_a, "Table 1: exponent of W/d"});
  f.coefficients.push_back({"b", kNaNd, kNaNd, paper_b, "Table 1: exponent of " + xname});
  if (!fit_W) f.coefficients.erase(f.coefficients.begin());
  const LinearFit lf = weighted_least_squares(rows, y, s);
  take_fit(f, lf);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    f.points.push_back({pts[i]->members, x[i], pts[i]->value.value, pts[i]->value.uncertainty,
                        lf.ok ? std::exp(y[i] - lf.residuals[i]) : kNaNd});
    for (const std::string& id : pts[i]->members) f.used.push_back(id);
  }
  if (!lf.ok) {
    f.reason = lf.reason;
    return f;
  }
  const std::size_t nb = lf.p.size() - 1;
  Coefficient& b = f.coefficients.back();
  b.value = lf.p[nb];
  b.uncertainty = std::sqrt(lf.cov[nb][nb]);
  if (fit_W && with_W) {
    f.coefficients[0].value = lf.p[1];
    f.coefficients[0].uncertainty = std::sqrt(lf.cov[1][1]);
    f.covariance = {{lf.cov[1][1], lf.cov[1][2]}, {lf.cov[2][1], lf.cov[2][2]}};
  } else {
    if (fit_W) f.coefficients[0].paper_note += " (not fitted: one W only)";
    f.covariance = fit_W ? std::vector<std::vector<double>>{{kNaNd, kNaNd}, {kNaNd, lf.cov[nb][nb]}}
                         : std::vector<std::vector<double>>{{lf.cov[nb][nb]}};
  }
  f.ok = true;
  return f;
}

CrossFit fit_constant(const std::vector<MemberRecord>& members, const std::string& name, const std::string& law,
                      const std::string& scalar, const std::string& coefficient, std::optional<double> paper,
                      const std::string& note, double theta_min) {
  CrossFit f;
  f.name = name;
  f.law = law;
  f.x_label = "tan theta";
  f.y_label = scalar;
  const std::vector<MergedPoint> pts = merge_seeds(steady_from(members, theta_min, f.excluded), scalar, f.excluded);
  std::vector<std::vector<double>> rows;
  std::vector<double> y, s;
  for (const MergedPoint& p : pts) {
    rows.push_back({1.0});
    y.push_back(p.value.value);
    s.push_back(p.value.uncertainty);
  }
  f.coefficients = {{coefficient, kNaNd, kNaNd, paper, note}};
  const LinearFit lf = weighted_least_squares(rows, y, s);
  take_fit(f, lf);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    f.points.push_back({pts[i].members, tan_deg(pts[i].theta), y[i], s[i], lf.ok ? y[i] - lf.residuals[i] : kNaNd});
    for (const std::string& id : pts[i].members) f.used.push_back(id);
  }
  if (!lf.ok) {
    f.reason = lf.reason;
    return f;
  }
  f.coefficients[0].value = lf.p[0];
  f.coefficients[0].uncertainty = std::sqrt(lf.cov[0][0]);
  f.covariance = lf.cov;
  f.ok = true;
  return f;
}

CrossFit theta_1_of_W(const std::vector<MemberRecord>& members) {
  CrossFit f;
  f.name = "theta_1_of_W";
  f.law = "theta_1(W): between the highest angle without steady flow (jammed or intermittent) and the lowest with it";
  f.x_label = "W/d";
  f.y_label = "theta_1 [deg]";
  std::map<long long, std::vector<campaign::AngleOutcome>> by_W;
  std::map<long long, std::vector<std::string>> ids;
  for (const MemberRecord& m : members) {
    const campaign::FlowPhase ph = campaign::phase_of_status(m.status);
    if (ph == campaign::FlowPhase::unknown) {
      f.excluded.push_back({m.id, "status " + m.status + " says nothing of the flow's phase"});
      continue;
    }
    by_W[std::llround(m.W * 1e6)].push_back({m.theta, ph});
    ids[std::llround(m.W * 1e6)].push_back(m.id);
  }
  for (const auto& [key, outcomes] : by_W) {
    const double W = key / 1e6;
    const campaign::Theta1Bracket b = campaign::theta1_bracket(outcomes);
    Coefficient c{"theta_1(W=" + num(W) + ")", kNaNd, kNaNd, std::nullopt,
                  "fig. 3 shows theta_1 falling with W (most below W = 20 d); the text gives no values"};
    if (b.closed()) {
      c.value = 0.5 * (b.lo + b.hi);
      c.uncertainty = 0.5 * (b.hi - b.lo);
      c.paper_note = "bracket [" + num(b.lo) + ", " + num(b.hi) + "] deg; " + c.paper_note;
      f.points.push_back({ids[key], W, c.value, c.uncertainty, c.value});
      for (const std::string& id : ids[key]) f.used.push_back(id);
      f.ok = true;
    } else {
      c.paper_note = std::string(b.hi == b.hi ? "steady at every angle run" : "no steady flow at any angle run") +
                     "; " + c.paper_note;
    }
    if (b.non_monotonic) c.paper_note = "some angle above the lowest steady one did not flow steadily; " + c.paper_note;
    f.coefficients.push_back(c);
  }
  if (!f.ok) f.reason = "no W has both a steady angle and a lower angle without steady flow";
  return f;
}

std::vector<CrossFit> cross_fits(const std::vector<MemberRecord>& members, const CrossFitOptions& o) {
  std::vector<CrossFit> out;
  out.push_back(fit_l_over_W(members, o));
  out.push_back(fit_h_over_W(members, o));
  out.push_back(derive_h_over_W_min(out[0], out[1]));
  out.push_back(fit_q_star_quadratic(members, o));
  out.push_back(fit_w_exponent(members, "Q_star", 2.5));
  out.push_back(fit_w_exponent(members, "V_max", 1.5));
  out.push_back(fit_w_exponent(members, "gammadot", 0.5));
  struct Law {
    const char* name;
    const char* y;
    const char* x;
    bool two;
    std::optional<double> a, b;
    bool fit_W;
  };
  const Law laws[] = {
      {"Q_star_power_law_regime_I", "Q_star", "h_over_W", false, 2.5, 3.5, true},
      {"Q_star_power_law_regime_II", "Q_star", "h_over_W", true, 2.5, 2.0, true},
      {"V_max_power_law_regime_I", "V_max", "h_over_W", false, 1.5, 2.5, true},
      {"V_max_power_law_regime_II", "V_max", "h_over_W", true, 1.5, 1.0, true},
      {"gammadot_power_law_regime_I", "gammadot", "h_over_W", false, 0.5, 1.5, true},
      {"gammadot_power_law_regime_II", "gammadot", "h_over_W", true, 0.5, 0.0, true},
      {"V_max_vs_Q_star_regime_I", "V_max_over_W32", "Q_star_over_W52", false, std::nullopt, 5.0 / 7.0, false},
      {"V_max_vs_Q_star_regime_II", "V_max_over_W32", "Q_star_over_W52", true, std::nullopt, 0.5, false},
      {"l_over_W_vs_h_over_W_regime_I", "l_over_W", "h_over_W", false, std::nullopt, 2.5, false},
      {"l_over_W_vs_h_over_W_regime_II", "l_over_W", "h_over_W", true, std::nullopt, 1.0, false},
  };
  for (const Law& l : laws) out.push_back(fit_power_law(members, l.name, l.y, l.x, l.two, l.a, l.b, l.fit_W, o));
  out.push_back(fit_constant(members, "kappa_regime_II", "kappa = gamma-dot d/sqrt(g W) at z = 0, constant for theta >= theta_c",
                             "kappa", "kappa", 0.4, "section 4.4 (flux densities): kappa about 0.4, consistent with fig. 10b", o.theta_c));
  out.push_back(fit_constant(members, "h_over_lambda", "h = s lambda: the creep decay length lambda proportional to h",
                             "h_over_lambda", "s", 6.0, "section 4.3 and fig. 11c: slope about 6, in both regimes", -90.0));
  out.push_back(fit_constant(members, "chi_Txx_gammadot", "T_xx ~ gamma-dot^chi over each member's depth (fig. 15)",
                             "chi_Txx_gammadot", "chi", 1.5,
                             "section 4.6 and fig. 15: about 1.5 over the whole curve, independent of theta and W", -90.0));
  out.push_back(theta_1_of_W(members));
  return out;
}

}  // namespace chute::analysis
