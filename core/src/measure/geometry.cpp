#include "chute/measure/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace chute::measure {

namespace {

constexpr double kPi = 3.14159265358979323846;

// atan2(y, x) for y, x >= 0, through atan (about half the cost of atan2 here)
double atan2_positive(double y, double x) {
  if (y <= x) return x > 0 ? std::atan(y / x) : 0.0;
  return 0.5 * kPi - std::atan(x / y);
}

// Volume with y - yc > a and z - zc > b for a, b >= 0 (origin at the centre).
// Q = H(c) - H(b), c = sqrt(r^2 - a^2), with H the antiderivative over u = z of the
// area of the disk of radius sqrt(r^2 - u^2) beyond y = a:
//   H(u) = (r^2 u - u^3/3) acos(a/rho) - a (r^2 - a^2/3) asin(u/c)
//          - (2/3) a u s + (2/3) r^3 atan(a u / (r s)),   s = sqrt(c^2 - u^2).
double beyond_corner_positive(double r, double a, double b) {
  const double r2 = r * r;
  if (a * a + b * b >= r2) return 0.0;
  const double c2 = r2 - a * a;
  const double s = std::sqrt(std::max(0.0, c2 - b * b));
  const double hc = kPi * r2 * r / 3.0 - 0.5 * kPi * a * (r2 - a * a / 3.0);
  const double hb = (r2 * b - b * b * b / 3.0) * atan2_positive(s, a) -
                    a * (r2 - a * a / 3.0) * atan2_positive(b, s) - (2.0 / 3.0) * a * b * s +
                    (2.0 / 3.0) * r2 * r * atan2_positive(a * b, r * s);
  return std::max(0.0, hc - hb);
}

// Volume with z - zc > t.
double sphere_above(double r, double t) { return sphere_below(r, -t); }

}  // namespace

double sphere_below(double r, double t) {
  if (t <= -r) return 0.0;
  if (t >= r) return (4.0 / 3.0) * kPi * r * r * r;
  // segment of height r + t: pi (r + t)^2 (2r - t) / 3
  const double h = r + t;
  return kPi * h * h * (3.0 * r - h) / 3.0;
}

double sphere_slab_volume(double r, double zc, double z0, double z1) {
  if (!(z1 > z0)) return 0.0;
  // the smaller of the two segments is subtracted to limit cancellation
  const double lo = z0 - zc, hi = z1 - zc;
  if (hi <= 0) return sphere_below(r, hi) - sphere_below(r, lo);
  if (lo >= 0) return sphere_above(r, lo) - sphere_above(r, hi);
  return (4.0 / 3.0) * kPi * r * r * r - sphere_below(r, lo) - sphere_above(r, hi);
}

double sphere_below_corner(double r, double a, double b) {
  if (a <= -r || b <= -r) return 0.0;
  if (a >= r) return sphere_below(r, b);
  if (b >= r) return sphere_below(r, a);
  // by reflection everything follows from Q = volume with y > |a| and z > |b|
  const double ya = std::fabs(a), zb = std::fabs(b);
  const double q = beyond_corner_positive(r, ya, zb);
  if (a >= 0 && b >= 0) return (4.0 / 3.0) * kPi * r * r * r - sphere_above(r, ya) - sphere_above(r, zb) + q;
  if (a < 0 && b >= 0) return sphere_above(r, ya) - q;
  if (a >= 0) return sphere_above(r, zb) - q;
  return q;
}

double sphere_cell_volume(double r, double yc, double zc, double y0, double y1, double z0,
                          double z1) {
  if (!(y1 > y0) || !(z1 > z0)) return 0.0;
  const double a0 = y0 - yc, a1 = y1 - yc, b0 = z0 - zc, b1 = z1 - zc;
  const double v = sphere_below_corner(r, a1, b1) - sphere_below_corner(r, a0, b1) -
                   sphere_below_corner(r, a1, b0) + sphere_below_corner(r, a0, b0);
  return std::max(0.0, v);
}

}  // namespace chute::measure
