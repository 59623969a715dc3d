#include "chute/analysis/fits.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

namespace chute::analysis {

namespace {

bool finite(double v) { return std::isfinite(v); }

// --- Levenberg–Marquardt with a forward-difference Jacobian ---
// residual(p, r) fills r (size m). Returns true when the cost stopped decreasing
// (relative change below 1e-12) within max_iter iterations.
template <class Residual>
bool levenberg_marquardt(Residual&& residual, Eigen::VectorXd& p, int m, int max_iter = 200) {
  const int n = static_cast<int>(p.size());
  Eigen::VectorXd r(m), r_new(m), r_step(m);
  Eigen::MatrixXd J(m, n);
  residual(p, r);
  double cost = r.squaredNorm();
  if (!finite(cost)) return false;
  double lambda = 1e-3;
  for (int it = 0; it < max_iter; ++it) {
    for (int j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(std::fabs(p[j]), 1e-3);
      Eigen::VectorXd q = p;
      q[j] += h;
      residual(q, r_step);
      J.col(j) = (r_step - r) / h;
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool accepted = false;
    while (lambda < 1e12) {
      Eigen::MatrixXd M = A;
      for (int j = 0; j < n; ++j) M(j, j) += lambda * std::max(A(j, j), 1e-12);
      const Eigen::VectorXd step = M.ldlt().solve(-g);
      const Eigen::VectorXd q = p + step;
      residual(q, r_new);
      const double c = r_new.squaredNorm();
      if (finite(c) && c <= cost) {
        const bool small = (cost - c) <= 1e-12 * cost + 1e-300;
        p = q;
        r = r_new;
        cost = c;
        lambda = std::max(lambda / 3.0, 1e-12);
        accepted = true;
        if (small) return true;
        break;
      }
      lambda *= 4.0;
    }
    if (!accepted) return true;  // no descent direction left: at a minimum
  }
  return false;
}

// Running mean over +-half slabs, skipping NaN.
std::vector<double> running_mean(const std::vector<double>& a, int half) {
  std::vector<double> out(a.size(), kNaN);
  const int n = static_cast<int>(a.size());
  for (int k = 0; k < n; ++k) {
    double s = 0;
    int c = 0;
    for (int j = std::max(0, k - half); j <= std::min(n - 1, k + half); ++j) {
      if (finite(a[j])) {
        s += a[j];
        ++c;
      }
    }
    if (c > 0 && finite(a[k])) out[k] = s / c;
  }
  return out;
}

double slab_height(const std::vector<double>& z) { return z.size() >= 2 ? z[1] - z[0] : 1.0; }

// shape of the cosh profile, f(0) = 0, f(+-1) = 1; eta = 2y/W, q = W/(2 Delta)
double cosh_shape(double eta, double q) {
  if (q < 1e-6) return eta * eta;
  const double s = std::sinh(0.5 * q * eta) / std::sinh(0.5 * q);
  return s * s;
}

}  // namespace

Scalar fit_temperature_exponent(const std::vector<double>& z, const std::vector<double>& vx,
                                const std::vector<double>& Txx, double z_lo, double z_hi) {
  Scalar out;
  out.unit = "1";
  std::vector<double> x, y;
  for (std::size_t k = 1; k + 1 < z.size() && k + 1 < vx.size() && k < Txx.size(); ++k) {
    if (z[k] < z_lo || z[k] > z_hi) continue;
    const double g = (vx[k + 1] - vx[k - 1]) / (z[k + 1] - z[k - 1]);
    if (!(g > 0) || !(Txx[k] > 0) || !std::isfinite(g) || !std::isfinite(Txx[k])) continue;
    x.push_back(std::log(g));
    y.push_back(std::log(Txx[k]));
  }
  const std::size_t n = x.size();
  if (n < 4) {
    out.reason = "fewer than 4 slabs with a positive strain rate and temperature in the band";
    return out;
  }
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += x[i] / n;
    my += y[i] / n;
  }
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  if (!(sxx > 0)) {
    out.reason = "the strain rate is the same in every slab of the band";
    return out;
  }
  const double slope = sxy / sxx;
  double rss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = y[i] - my - slope * (x[i] - mx);
    rss += r * r;
  }
  out.value = slope;
  out.uncertainty = std::sqrt(rss / static_cast<double>(n - 2) / sxx);
  return out;
}

double block_standard_error(const std::vector<double>& a) {
  double s = 0;
  int n = 0;
  for (double v : a) {
    if (finite(v)) {
      s += v;
      ++n;
    }
  }
  if (n < 2) return kNaN;
  const double mean = s / n;
  double ss = 0;
  for (double v : a) {
    if (finite(v)) ss += (v - mean) * (v - mean);
  }
  return std::sqrt(ss / (static_cast<double>(n) * (n - 1)));
}

TanhFit fit_volume_fraction(const std::vector<double>& z, const std::vector<double>& nu, double z_min) {
  TanhFit fit;
  std::vector<double> zs, ns;
  for (std::size_t k = 0; k < z.size() && k < nu.size(); ++k) {
    if (z[k] >= z_min && finite(nu[k])) {
      zs.push_back(z[k]);
      ns.push_back(nu[k]);
    }
  }
  if (zs.size() < 5) {
    fit.reason = "fewer than 5 slabs above the base";
    return fit;
  }
  const double dz = slab_height(zs);
  const std::vector<double> smooth = running_mean(ns, std::max(1, static_cast<int>(std::lround(1.0 / dz))));
  double nu0 = 0;
  for (double v : smooth) {
    if (finite(v)) nu0 = std::max(nu0, v);
  }
  if (!(nu0 > 0)) {
    fit.reason = "no grains above the base";
    return fit;
  }
  // from the top down: the first slabs above 0.119, 0.5 and 0.881 of nu0 (tanh(+-1))
  const int n = static_cast<int>(zs.size());
  auto first_from_top = [&](double level) {
    for (int k = n - 1; k >= 0; --k) {
      if (finite(smooth[k]) && smooth[k] >= level) return k;
    }
    return -1;
  };
  const int k_half = first_from_top(0.5 * nu0);
  if (k_half == n - 1) {
    fit.reason = "no free surface in the grid: nu stays above nu0/2 at the top";
    return fit;
  }
  const int k_lo = first_from_top(0.1192 * nu0), k_hi = first_from_top(0.8808 * nu0);
  const double l0 = std::max(dz, zs[k_lo] - zs[k_hi]);
  Eigen::VectorXd p(3);
  p << nu0, zs[k_half], std::log(l0);
  auto residual = [&](const Eigen::VectorXd& q, Eigen::VectorXd& r) {
    const double l = std::exp(q[2]);
    for (int k = 0; k < n; ++k) r[k] = 0.5 * q[0] * (1.0 + std::tanh(2.0 * (q[1] - zs[k]) / l)) - ns[k];
  };
  if (!levenberg_marquardt(residual, p, n)) {
    fit.reason = "Levenberg-Marquardt did not converge";
    return fit;
  }
  const double l = std::exp(p[2]);
  if (!(p[0] > 0 && p[0] <= 1) || !finite(l) || !(p[1] >= zs.front() && p[1] <= zs.back()) ||
      l > 2.0 * (zs.back() - zs.front())) {
    fit.reason = "fit left the admissible range (0 < nu0 <= 1, z0 inside the profile, l below twice its height)";
    return fit;
  }
  fit.ok = true;
  fit.nu0 = p[0];
  fit.z0 = p[1];
  fit.l = l;
  return fit;
}

ShearFit fit_inflection(const std::vector<double>& z, const std::vector<double>& vx,
                        const std::vector<double>& weight, const std::vector<bool>& use,
                        double half_window) {
  ShearFit fit;
  const int n = static_cast<int>(z.size());
  std::vector<double> slope(n, kNaN), value(n, kNaN);
  for (int k = 0; k < n; ++k) {
    if (!use[k] || !finite(vx[k])) continue;
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
    int count = 0;
    for (int j = 0; j < n; ++j) {
      const double u = (z[j] - z[k]) / half_window;
      if (std::fabs(u) > 1.0 + 1e-9 || !finite(vx[j]) || !(weight[j] > 0)) continue;
      const Eigen::Vector4d b(1.0, u, u * u, u * u * u);
      A += weight[j] * b * b.transpose();
      rhs += weight[j] * vx[j] * b;
      ++count;
    }
    if (count < 5) continue;
    const Eigen::Vector4d c = A.ldlt().solve(rhs);
    if (!c.allFinite()) continue;
    slope[k] = c[1] / half_window;
    value[k] = c[0];
  }
  int best = -1;
  for (int k = 0; k < n; ++k) {
    if (finite(slope[k]) && (best < 0 || slope[k] > slope[best])) best = k;
  }
  if (best < 0) {
    fit.reason = "too few slabs for a local slope (5 within the window)";
    return fit;
  }
  if (!(slope[best] > 0)) {
    fit.reason = "v_x does not increase with height";
    return fit;
  }
  double shift = 0, peak = slope[best];
  if (best > 0 && best + 1 < n && finite(slope[best - 1]) && finite(slope[best + 1])) {
    const double a = slope[best - 1], b = slope[best], c = slope[best + 1];
    const double curv = a - 2.0 * b + c;
    if (curv < 0) {
      shift = std::clamp(0.5 * (a - c) / curv, -0.5, 0.5);
      peak = b - 0.25 * (a - c) * shift;
    }
  }
  const double dz = slab_height(z);
  fit.ok = true;
  fit.gammadot = peak;
  fit.z_i = z[best] + shift * dz;
  fit.v_i = value[best] + slope[best] * shift * dz;
  return fit;
}

CreepFit fit_creep(const std::vector<double>& z, const std::vector<double>& vx,
                   const std::vector<double>& sigma, const std::vector<int>& slabs) {
  CreepFit fit;
  double sw = 0, swz = 0, swl = 0;
  std::vector<int> used;
  std::vector<double> w;
  for (int k : slabs) {
    if (k < 0 || k >= static_cast<int>(z.size()) || !finite(vx[k]) || !(vx[k] > 0)) continue;
    double wk = 1.0;
    if (!sigma.empty() && finite(sigma[k]) && sigma[k] > 0) wk = (vx[k] / sigma[k]) * (vx[k] / sigma[k]);
    used.push_back(k);
    w.push_back(wk);
    sw += wk;
    swz += wk * z[k];
    swl += wk * std::log(vx[k]);
  }
  if (used.size() < 3) {
    fit.reason = "fewer than 3 slabs with a resolved positive v_x in the creeping zone";
    return fit;
  }
  const double zr = swz / sw, lr = swl / sw;
  double szz = 0, szl = 0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    const double dzr = z[used[i]] - zr;
    szz += w[i] * dzr * dzr;
    szl += w[i] * dzr * (std::log(vx[used[i]]) - lr);
  }
  if (!(szz > 0)) {
    fit.reason = "creeping-zone slabs at a single height";
    return fit;
  }
  const double slope = szl / szz;
  if (!(slope > 0)) {
    fit.reason = "v_x does not decay with depth in the creeping zone";
    return fit;
  }
  fit.ok = true;
  fit.lambda = 1.0 / slope;
  fit.z_ref = zr;
  fit.ln_v_ref = lr;
  fit.slabs = used;
  fit.z_top = z[*std::max_element(used.begin(), used.end())];
  fit.z_bottom = z[*std::min_element(used.begin(), used.end())];
  return fit;
}

CoshFit fit_sidewall(const std::vector<double>& y, const std::vector<double>& vx,
                     const std::vector<double>& weight, double W) {
  CoshFit fit;
  std::vector<double> eta, v, w;
  for (std::size_t j = 0; j < y.size(); ++j) {
    if (finite(vx[j]) && weight[j] > 0) {
      eta.push_back(2.0 * y[j] / W);
      v.push_back(vx[j]);
      w.push_back(weight[j]);
    }
  }
  if (eta.size() < 3) {
    fit.reason = "fewer than 3 transverse cells with grains in the band";
    return fit;
  }
  // for a given q the model v = v_c (1 - f) + v_s f is linear: solve it, return the cost
  auto solve = [&](double q, double& vc, double& vs) {
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    for (std::size_t i = 0; i < eta.size(); ++i) {
      const double f = cosh_shape(eta[i], q), g = 1.0 - f;
      a11 += w[i] * g * g;
      a12 += w[i] * g * f;
      a22 += w[i] * f * f;
      b1 += w[i] * g * v[i];
      b2 += w[i] * f * v[i];
    }
    const double det = a11 * a22 - a12 * a12;
    if (!(det > 1e-12 * a11 * a22)) return kNaN;
    vc = (a22 * b1 - a12 * b2) / det;
    vs = (a11 * b2 - a12 * b1) / det;
    double cost = 0;
    for (std::size_t i = 0; i < eta.size(); ++i) {
      const double f = cosh_shape(eta[i], q);
      const double r = vc * (1.0 - f) + vs * f - v[i];
      cost += w[i] * r * r;
    }
    return cost;
  };
  constexpr double q_max = 60.0;
  constexpr int grid = 240;
  double vc = 0, vs = 0;
  int best = -1;
  double best_cost = kNaN;
  auto q_at = [&](int i) { return q_max * (static_cast<double>(i) / grid) * (static_cast<double>(i) / grid); };
  for (int i = 0; i <= grid; ++i) {
    const double c = solve(q_at(i), vc, vs);
    if (finite(c) && (best < 0 || c < best_cost)) {
      best = i;
      best_cost = c;
    }
  }
  if (best < 0) {
    fit.reason = "transverse cells too few or all at one |y|";
    return fit;
  }
  double q = q_at(best);
  if (best > 0 && best < grid) {
    // golden-section refinement between the neighbouring grid points
    double a = q_at(best - 1), b = q_at(best + 1);
    const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - gr * (b - a), x2 = a + gr * (b - a);
    double f1 = solve(x1, vc, vs), f2 = solve(x2, vc, vs);
    for (int it = 0; it < 80; ++it) {
      if (f1 < f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - gr * (b - a);
        f1 = solve(x1, vc, vs);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + gr * (b - a);
        f2 = solve(x2, vc, vs);
      }
    }
    q = 0.5 * (a + b);
  }
  solve(q, vc, vs);
  fit.ok = true;
  fit.v_c = vc;
  // The wall value is an extrapolation: the outermost cell carries a fraction `reach` of the
  // drop v_c - v_s, and an error there reaches v_s amplified by 1/reach. Past a tenfold
  // amplification (a wall layer thinner than the cells) v_s is not measured.
  double eta_out = 0;
  for (double e : eta) eta_out = std::max(eta_out, std::fabs(e));
  const double reach = cosh_shape(eta_out, q);
  constexpr double kMinReach = 0.1;
  if (reach >= kMinReach) {
    fit.v_s = vs;
  } else {
    char why[200];
    std::snprintf(why, sizeof why,
                  "the wall layer (Delta_vx = %.2g d) is thinner than the cells: the fit would extrapolate "
                  "from |y| = %.3g to the wall with a %.0fx amplification; use a smaller sampling.dy",
                  q > 0 ? 0.5 * W / q : 0.0, 0.5 * W * eta_out, 1.0 / reach);
    fit.v_s_reason = why;
  }
  if (best == 0) {
    fit.delta_reason = "transverse profile no more curved than a parabola: Delta_vx >> W/2";
  } else if (best == grid) {
    fit.delta_reason = "transverse profile flatter than the steepest cosh searched (Delta_vx < W/120)";
  } else {
    fit.delta = 0.5 * W / q;
  }
  return fit;
}

double interpolate(const std::vector<double>& z, const std::vector<double>& v, double zq) {
  for (std::size_t k = 0; k + 1 < z.size() && k + 1 < v.size(); ++k) {
    if (zq >= z[k] && zq <= z[k + 1]) {
      if (!finite(v[k]) || !finite(v[k + 1])) return kNaN;
      const double t = (zq - z[k]) / (z[k + 1] - z[k]);
      return (1.0 - t) * v[k] + t * v[k + 1];
    }
  }
  return kNaN;
}

std::vector<double> savitzky_golay(const std::vector<double>& v, int window, int degree) {
  const int n = static_cast<int>(v.size());
  std::vector<double> out(v.size(), kNaN);
  if (n == 0) return out;
  window = std::min(window, n % 2 == 1 ? n : n - 1);
  if (window < 1) window = 1;
  degree = std::clamp(degree, 0, window - 1);
  const int half = window / 2;
  // the polynomial fitted over points [lo, lo + window), evaluated at point k
  auto fit_at = [&](int lo, int k) {
    const int m = degree + 1;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(m);
    const int c = lo + half;
    int used = 0;
    for (int i = lo; i < lo + window && i < n; ++i) {
      if (!finite(v[i])) continue;
      Eigen::VectorXd p(m);
      const double u = static_cast<double>(i - c) / std::max(1, half);
      p[0] = 1.0;
      for (int e = 1; e < m; ++e) p[e] = p[e - 1] * u;
      A += p * p.transpose();
      b += v[i] * p;
      ++used;
    }
    if (used < m) return kNaN;
    const Eigen::VectorXd coef = A.ldlt().solve(b);
    const double u = static_cast<double>(k - c) / std::max(1, half);
    double r = 0, pw = 1;
    for (int e = 0; e < m; ++e, pw *= u) r += coef[e] * pw;
    return finite(r) ? r : kNaN;
  };
  for (int k = 0; k < n; ++k) {
    const int lo = std::clamp(k - half, 0, std::max(0, n - window));
    out[k] = fit_at(lo, k);
  }
  return out;
}

WallLayer fit_wall_layer(const std::vector<double>& y, const std::vector<double>& nu, double W) {
  WallLayer f;
  const int n = static_cast<int>(std::min(y.size(), nu.size()));
  if (n < 5) {
    f.reason = "fewer than 5 transverse cells";
    return f;
  }
  const double dy = (y[n - 1] - y[0]) / (n - 1);
  int window = static_cast<int>(std::lround(4.0 / dy));
  if (window % 2 == 0) ++window;
  window = std::max(window, 5);
  const std::vector<double> s = savitzky_golay(nu, window, 3);
  // the centre: the one or two points nearest y = 0
  double centre = 0;
  int nc = 0;
  for (int j = 0; j < n; ++j) {
    if (std::fabs(y[j]) <= 0.5 * dy + 1e-9 && finite(s[j])) {
      centre += s[j];
      ++nc;
    }
  }
  if (nc == 0 || !finite(s[0]) || !finite(s[n - 1])) {
    f.reason = "no smoothed volume fraction at the centre or at a wall";
    return f;
  }
  centre /= nc;
  double total = 0, wall_sum = 0;
  for (int side = 0; side < 2; ++side) {
    const double wall = side == 0 ? s[0] : s[n - 1];
    wall_sum += wall;
    if (!(centre - wall > 1e-6 * std::fabs(centre))) {
      f.reason = "the smoothed volume fraction is not lower at the wall than at the centre";
      return f;
    }
    const double level = wall + 0.9 * (centre - wall);
    double dist = kNaN;
    for (int i = 0; i < n / 2 + 1; ++i) {
      const int j = side == 0 ? i : n - 1 - i;
      const int jp = side == 0 ? j - 1 : j + 1;
      if (finite(s[j]) && s[j] >= level) {
        const double wall_y = side == 0 ? -0.5 * W : 0.5 * W;
        double yc = y[j];
        if (i > 0 && finite(s[jp]) && s[j] > s[jp]) yc = y[jp] + (level - s[jp]) / (s[j] - s[jp]) * (y[j] - y[jp]);
        dist = std::fabs(yc - wall_y);
        break;
      }
    }
    if (!finite(dist)) {
      f.reason = "the smoothed volume fraction does not reach the centre's value";
      return f;
    }
    total += dist;
  }
  f.ok = true;
  f.delta = 0.5 * total;
  f.nu_wall = 0.5 * wall_sum;
  f.nu_centre = centre;
  return f;
}

KinkFit fit_kink(const std::vector<double>& x_in, const std::vector<double>& y_in) {
  KinkFit fit;
  std::vector<std::pair<double, double>> pts;
  for (std::size_t i = 0; i < x_in.size() && i < y_in.size(); ++i) {
    if (finite(x_in[i]) && finite(y_in[i])) pts.emplace_back(x_in[i], y_in[i]);
  }
  std::sort(pts.begin(), pts.end());
  const int n = static_cast<int>(pts.size());
  if (n < 6) {
    fit.reason = "fewer than 6 points (3 each side of the kink)";
    return fit;
  }
  // for a kink at c the model y = a + b1 min(x - c, 0) + b2 max(x - c, 0) is linear
  auto solve = [&](double c, Eigen::Vector3d& coef) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    for (const auto& [x, y] : pts) {
      const Eigen::Vector3d b(1.0, std::min(x - c, 0.0), std::max(x - c, 0.0));
      A += b * b.transpose();
      r += y * b;
    }
    coef = A.ldlt().solve(r);
    double cost = 0;
    for (const auto& [x, y] : pts) {
      const double e = coef[0] + coef[1] * std::min(x - c, 0.0) + coef[2] * std::max(x - c, 0.0) - y;
      cost += e * e;
    }
    return coef.allFinite() ? cost : kNaN;
  };
  double best_cost = kNaN, best_c = kNaN;
  Eigen::Vector3d coef;
  for (int i = 2; i + 3 < n; ++i) {  // c between points i and i + 1: >= 3 each side
    const double lo = pts[i].first, hi = pts[i + 1].first;
    for (int s = 0; s <= 20; ++s) {
      const double c = lo + (hi - lo) * s / 20.0;
      const double cost = solve(c, coef);
      if (finite(cost) && !(cost >= best_cost)) {
        best_cost = cost;
        best_c = c;
      }
    }
  }
  if (!finite(best_c)) {
    fit.reason = "points all at one x";
    return fit;
  }
  solve(best_c, coef);
  fit.ok = true;
  fit.x_kink = best_c;
  fit.y_kink = coef[0];
  fit.slope_below = coef[1];
  fit.slope_above = coef[2];
  return fit;
}

namespace {

enum Index {
  iNu0, iZ0, iL, iH, iVmax, iGd, iDepthI, iVi, iLambda, iVs, iVc, iDelta, iKappa, iVmaxS,
  iLW, iHL, iNcCreep, iWyRatio,
  iVHalfL, iNu0Int, iNcPlat, iNcPlatW, iNcHalf, iNuKink, iNcKink, iFluxOut, iLambdaEq, iVsVmax,
  kCount
};

struct Estimate {
  double v[kCount];
  std::string why[kCount];
  Estimate() { std::fill(v, v + kCount, kNaN); }
  void fail(int i, const std::string& reason) {
    v[i] = kNaN;
    if (why[i].empty()) why[i] = reason;
  }
};

// Windows fixed by the whole-period fit and reused by the blocks.
struct Windows {
  bool set = false;
  std::vector<int> creep_slabs;
  double creep_lo = kNaN, creep_hi = kNaN;  // the creeping zone (N_c average)
  double band_lo = kNaN, band_hi = kNaN;    // depths -l/2 .. l/2 as heights
};

Estimate estimate(const FlowProfile& P, const SidewallProfile& S, double W, const AnalysisOptions& opt,
                  const std::vector<double>& vx_sigma, Windows& win, FlowScalars* details) {
  Estimate e;
  const std::size_t n = P.z.size();
  if (n == 0) {
    for (int i = 0; i < kCount; ++i) e.fail(i, "no profile (no samples)");
    return e;
  }
  const double dz = slab_height(P.z);
  const double z_min = P.z.front() - 0.5 * dz + opt.base_exclusion;
  const TanhFit tf = fit_volume_fraction(P.z, P.nu, z_min);
  if (details) details->tanh = tf;
  if (!tf.ok) {
    for (int i = 0; i < kCount; ++i) e.fail(i, "volume-fraction fit failed: " + tf.reason);
    return e;
  }
  e.v[iNu0] = tf.nu0;
  e.v[iZ0] = tf.z0;
  e.v[iL] = tf.l;
  e.v[iLW] = tf.l / W;

  // windows of the whole period
  if (!win.set) {
    win.set = true;
    win.band_lo = tf.z0 - 0.5 * tf.l;
    win.band_hi = tf.z0 + 0.5 * tf.l;
    win.creep_lo = z_min;
    win.creep_hi = tf.z0 - tf.l;
    for (int k = static_cast<int>(n) - 1; k >= 0; --k) {
      if (P.z[k] > win.creep_hi) continue;
      if (P.z[k] < z_min) break;
      const double s = vx_sigma.empty() ? kNaN : vx_sigma[k];
      const bool resolved = finite(P.vx[k]) && P.vx[k] > 0 && (!finite(s) || P.vx[k] > 2.0 * s);
      if (!resolved) break;
      win.creep_slabs.push_back(k);
    }
  }

  // V_max and the slabs of the shear-rate search
  std::vector<bool> use(n, false);
  for (std::size_t k = 0; k < n; ++k) {
    use[k] = P.z[k] >= z_min && P.nu[k] >= opt.dilute_cut * tf.nu0 && finite(P.vx[k]);
  }
  const std::vector<double> vs = running_mean(P.vx, std::max(0, static_cast<int>(std::lround(0.5 / dz))));
  for (std::size_t k = 0; k < n; ++k) {
    if (use[k] && finite(vs[k]) && !(vs[k] <= e.v[iVmax])) e.v[iVmax] = vs[k];
  }
  if (!finite(e.v[iVmax])) e.fail(iVmax, "no slab dense enough for V_max");
  e.v[iVHalfL] = interpolate(P.z, P.vx, tf.z0 + 0.5 * tf.l);
  if (!finite(e.v[iVHalfL])) e.fail(iVHalfL, "depth -l/2 lies outside the slabs with grains");

  // nu0 away from the wall layers
  if (!P.nu_interior.empty()) {
    const TanhFit ti = fit_volume_fraction(P.z, P.nu_interior, z_min);
    if (ti.ok) {
      e.v[iNu0Int] = ti.nu0;
    } else {
      e.fail(iNu0Int, "volume-fraction fit of the interior cells failed: " + ti.reason);
    }
  } else {
    e.fail(iNu0Int, "no transverse cell lies more than 2 d from both walls");
  }

  // flux outside the flowing zone [-l/2, l/2]
  if (!P.phi.empty()) {
    double all = 0, inside = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (!finite(P.phi[k])) continue;
      const double lo = std::max(P.z[k] - 0.5 * dz, tf.z0 - 0.5 * tf.l);
      const double hi = std::min(P.z[k] + 0.5 * dz, tf.z0 + 0.5 * tf.l);
      all += P.phi[k] * dz;
      if (hi > lo) inside += P.phi[k] * (hi - lo);
    }
    if (all > 0) {
      e.v[iFluxOut] = 1.0 - inside / all;
    } else {
      e.fail(iFluxOut, "no downstream flux");
    }
  } else {
    e.fail(iFluxOut, "no flux-density profile");
  }
  e.v[iVmaxS] = e.v[iVmax] / (std::sqrt(W) * tf.l);
  if (!finite(e.v[iVmaxS])) e.fail(iVmaxS, e.why[iVmax]);

  const double half = std::max({1.0, 0.25 * tf.l, 2.5 * dz});
  const ShearFit sf = fit_inflection(P.z, P.vx, P.mass, use, half);
  if (details) details->shear = sf;
  if (sf.ok) {
    e.v[iGd] = sf.gammadot;
    e.v[iDepthI] = tf.z0 - sf.z_i;
    e.v[iVi] = sf.v_i;
    e.v[iH] = tf.z0 - sf.z_i + sf.v_i / sf.gammadot + 0.5 * tf.l;
    e.v[iHL] = e.v[iH] / tf.l;
    e.v[iKappa] = sf.gammadot / std::sqrt(W);
    // w_y interpolated at the inflection point against gamma-dot / 2
    if (!P.wy.empty()) {
      const double u = (sf.z_i - P.z.front()) / dz;
      const int k = std::clamp(static_cast<int>(std::floor(u)), 0, static_cast<int>(n) - 2);
      const double t = u - k;
      const double wy = (1.0 - t) * P.wy[k] + t * P.wy[k + 1];
      e.v[iWyRatio] = wy / (0.5 * sf.gammadot);
      if (!finite(e.v[iWyRatio])) e.fail(iWyRatio, "no w_y at the inflection point");
    } else {
      e.fail(iWyRatio, "no w_y profile");
    }
  } else {
    for (int i : {iGd, iDepthI, iVi, iH, iHL, iKappa, iWyRatio}) e.fail(i, "shear-rate fit failed: " + sf.reason);
  }

  // creeping zone
  const CreepFit cf = fit_creep(P.z, P.vx, vx_sigma, win.creep_slabs);
  if (details) details->creep = cf;
  if (cf.ok) {
    e.v[iLambda] = cf.lambda;
  } else {
    e.fail(iLambda, "creep fit failed: " + cf.reason);
  }
  const CreepFit ce = fit_creep(P.z, P.vx, {}, win.creep_slabs);
  if (ce.ok) {
    e.v[iLambdaEq] = ce.lambda;
  } else {
    e.fail(iLambdaEq, "creep fit failed: " + ce.reason);
  }

  // contact numbers: the plateau below depth 2 l, its half height, the N_c(nu) kink
  {
    double w = 0, s1 = 0, s2 = 0;
    for (std::size_t k = 0; k < n && !P.Nc.empty(); ++k) {
      if (P.z[k] >= z_min && P.z[k] <= tf.z0 - 2.0 * tf.l && finite(P.Nc[k]) && P.mass[k] > 0) {
        w += P.mass[k];
        s1 += P.mass[k] * P.Nc[k];
        const double nw = k < P.Nc_wall.size() && finite(P.Nc_wall[k]) ? P.Nc_wall[k] : kNaN;
        s2 += P.mass[k] * (P.Nc[k] + nw);
      }
    }
    if (w > 0) {
      e.v[iNcPlat] = s1 / w;
      e.v[iNcPlatW] = s2 / w;
      if (!finite(e.v[iNcPlatW])) e.fail(iNcPlatW, "no sidewall-contact profile");
      const double half = 0.5 * e.v[iNcPlat];
      for (int k = static_cast<int>(n) - 2; k >= 0; --k) {
        if (P.z[k] < z_min) break;
        if (!(P.nu[k] >= opt.dilute_cut * tf.nu0)) continue;  // a few grains high up
        if (finite(P.Nc[k]) && P.Nc[k] >= half) {
          const double a = P.Nc[k], b = finite(P.Nc[k + 1]) ? P.Nc[k + 1] : 0.0;
          const double zh = a > b ? P.z[k] + (a - half) / (a - b) * (P.z[k + 1] - P.z[k]) : P.z[k];
          e.v[iNcHalf] = tf.z0 - zh;
          break;
        }
      }
      if (!finite(e.v[iNcHalf])) e.fail(iNcHalf, "N_c never reaches half its plateau above the base");
    } else {
      const std::string why = "no slab with contacts deeper than 2 l above the base";
      for (int i : {iNcPlat, iNcPlatW, iNcHalf}) e.fail(i, why);
    }
    std::vector<double> kx, ky;
    for (std::size_t k = 0; k < n && !P.Nc.empty(); ++k) {
      if (P.z[k] >= z_min && P.nu[k] >= opt.dilute_cut * tf.nu0 && finite(P.Nc[k]) && P.Nc[k] > 0) {
        kx.push_back(P.nu[k]);
        ky.push_back(std::log(P.Nc[k]));
      }
    }
    const KinkFit kf = fit_kink(kx, ky);
    if (kf.ok) {
      e.v[iNuKink] = kf.x_kink;
      e.v[iNcKink] = std::exp(kf.y_kink);
    } else {
      for (int i : {iNuKink, iNcKink}) e.fail(i, "N_c(nu) kink fit failed: " + kf.reason);
    }
  }

  double nc_w = 0, nc_s = 0;
  for (std::size_t k = 0; k < n && !P.Nc.empty(); ++k) {
    if (P.z[k] >= win.creep_lo && P.z[k] <= win.creep_hi && finite(P.Nc[k]) && P.mass[k] > 0) {
      nc_w += P.mass[k];
      nc_s += P.mass[k] * P.Nc[k];
    }
  }
  if (nc_w > 0) {
    e.v[iNcCreep] = nc_s / nc_w;
  } else {
    e.fail(iNcCreep, "no slab with contacts deeper than depth l above the base");
  }

  // transverse band between depths -l/2 and l/2
  const std::size_t ny = S.y.size();
  std::vector<double> band_v(ny, kNaN), band_m(ny, 0.0);
  if (ny > 0 && S.mass.size() == S.z.size() * ny) {
    for (std::size_t j = 0; j < ny; ++j) {
      double m = 0, p = 0;
      for (std::size_t k = 0; k < S.z.size(); ++k) {
        const std::size_t c = k * ny + j;
        if (S.z[k] >= win.band_lo && S.z[k] <= win.band_hi && S.mass[c] > 0 && finite(S.vx[c])) {
          m += S.mass[c];
          p += S.mass[c] * S.vx[c];
        }
      }
      band_m[j] = m;
      if (m > 0) band_v[j] = p / m;
    }
  }
  const CoshFit cof = fit_sidewall(S.y, band_v, band_m, W);
  if (details) {
    details->cosh = cof;
    details->band_y = S.y;
    details->band_vx = band_v;
    details->band_z_lo = win.band_lo;
    details->band_z_hi = win.band_hi;
  }
  if (cof.ok) {
    if (finite(cof.v_s)) {
      e.v[iVs] = cof.v_s;
    } else {
      e.fail(iVs, cof.v_s_reason);
    }
    e.v[iVc] = cof.v_c;
    if (finite(cof.delta)) {
      e.v[iDelta] = cof.delta;
    } else {
      e.fail(iDelta, cof.delta_reason);
    }
  } else {
    for (int i : {iVs, iVc, iDelta}) e.fail(i, "sidewall fit failed: " + cof.reason);
  }
  e.v[iVsVmax] = e.v[iVs] / e.v[iVmax];
  if (!finite(e.v[iVsVmax])) e.fail(iVsVmax, !e.why[iVs].empty() ? e.why[iVs] : e.why[iVmax]);
  return e;
}

}  // namespace

FlowScalars analyse_flow(const FlowProfile& total, const std::vector<FlowProfile>& blocks,
                         const SidewallProfile& side_total,
                         const std::vector<SidewallProfile>& side_blocks, double W,
                         const AnalysisOptions& options) {
  FlowScalars out;
  // sigma of v_x per slab from the block spread
  std::vector<double> sigma(total.z.size(), kNaN);
  for (std::size_t k = 0; k < total.z.size(); ++k) {
    std::vector<double> a;
    for (const auto& b : blocks) {
      if (k < b.vx.size()) a.push_back(b.vx[k]);
    }
    sigma[k] = block_standard_error(a);
  }
  Windows win;
  const Estimate whole = estimate(total, side_total, W, options, sigma, win, &out);
  std::vector<Estimate> per_block;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const SidewallProfile& s = b < side_blocks.size() ? side_blocks[b] : SidewallProfile{};
    Windows w = win;
    per_block.push_back(estimate(blocks[b], s, W, options, {}, w, nullptr));
  }

  Scalar* slots[kCount] = {&out.nu0, &out.z0, &out.l, &out.h, &out.V_max, &out.gammadot,
                           &out.depth_inflection, &out.v_inflection, &out.lambda, &out.v_s,
                           &out.v_centre, &out.Delta_vx, &out.kappa, &out.V_max_scaled,
                           &out.l_over_W, &out.h_over_l, &out.Nc_creep, &out.wy_over_half_gammadot,
                           &out.V_at_minus_half_l, &out.nu0_interior, &out.Nc_plateau,
                           &out.Nc_plateau_with_walls, &out.depth_Nc_half, &out.nu_kink, &out.Nc_kink,
                           &out.flux_outside_flowing_zone, &out.lambda_equal_weights, &out.v_s_over_V_max};
  const char* units[kCount] = {"1", "d", "d", "d", "sqrt(gd)", "sqrt(g/d)", "d", "sqrt(gd)", "d",
                               "sqrt(gd)", "sqrt(gd)", "d", "1", "1", "1", "1", "1", "1",
                               "sqrt(gd)", "1", "1", "1", "d", "1", "1", "1", "d", "1"};
  for (int i = 0; i < kCount; ++i) {
    Scalar& s = *slots[i];
    s.unit = units[i];
    s.value = whole.v[i];
    if (!finite(s.value)) {
      s.value = kNaN;
      s.reason = whole.why[i].empty() ? "not available" : whole.why[i];
      continue;
    }
    std::vector<double> a;
    for (const auto& e : per_block) a.push_back(e.v[i]);
    int good = 0;
    for (double v : a) good += finite(v) ? 1 : 0;
    s.blocks = good;
    if (blocks.empty()) {
      s.uncertainty_reason = "no blocks";
    } else if (good < 3) {
      s.uncertainty_reason = "only " + std::to_string(good) + " of " + std::to_string(blocks.size()) +
                             " blocks gave an estimate";
    } else {
      s.uncertainty = block_standard_error(a);
    }
  }

  // a Delta_vx the blocks do not pin down is not a measurement
  if (out.Delta_vx.ok() && !(out.Delta_vx.uncertainty <= 0.5 * out.Delta_vx.value)) {
    char why[240];
    std::snprintf(why, sizeof why,
                  "ill-conditioned: the whole period gives %.3g d but the blocks scatter by %.3g d (more than "
                  "half of it); the transverse profile does not fix the sidewall length",
                  out.Delta_vx.value, out.Delta_vx.uncertainty);
    out.Delta_vx.reason = finite(out.Delta_vx.uncertainty) ? why : "ill-conditioned: " + out.Delta_vx.uncertainty_reason;
    out.Delta_vx.value = kNaN;
    out.Delta_vx.uncertainty = kNaN;
  }

  if (out.l_over_W.ok()) {
    out.regime = out.l_over_W.value >= 1.0 ? "II" : "I";
  } else {
    out.regime_reason = out.l_over_W.reason;
  }
  return out;
}

}  // namespace chute::analysis
