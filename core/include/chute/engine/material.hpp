#pragma once
// Contact material constants and the per-pair quantities derived from them.
#include <cmath>

namespace chute {

inline constexpr double kPi = 3.14159265358979323846;

/// Linear spring–dashpot material, reduced units (mg/d for stiffness).
struct Material {
  double kn = 5.6e6;                 ///< normal stiffness [mg/d], > 0
  double kt_over_kn = 2.0 / 7.0;     ///< tangential/normal stiffness ratio, >= 0
  double en = 0.88;                  ///< normal restitution, (0, 1]
  double mu_gg = 0.5;                ///< grain–grain Coulomb friction, >= 0
  double mu_gw = 0.5;                ///< grain–sidewall Coulomb friction, >= 0
};

/// Damping ratio zeta = -ln e / sqrt(pi^2 + ln^2 e); 0 for e = 1.
inline double damping_ratio(double en) {
  const double l = std::log(en);
  return -l / std::sqrt(kPi * kPi + l * l);
}

/// Normal damping coefficient giving restitution e_n exactly for a pair of effective mass m_eff.
inline double normal_damping(double kn, double m_eff, double zeta) {
  return 2.0 * zeta * std::sqrt(kn * m_eff);
}

/// Duration of a binary contact of the damped linear oscillator.
inline double contact_duration(double kn, double m_eff, double en) {
  const double zeta = damping_ratio(en);
  return kPi / (std::sqrt(kn / m_eff) * std::sqrt(1.0 - zeta * zeta));
}

/// Largest stable dt/t_c of velocity Verlet: dt < 2/omega0 with t_c = pi/(omega0 sqrt(1-zeta^2)).
inline double verlet_stability_limit(double en) {
  const double zeta = damping_ratio(en);
  return 2.0 * std::sqrt(1.0 - zeta * zeta) / kPi;
}

/// Largest dt/t_c a dense bed runs stably at: in a chain of equal grains the fastest mode
/// has omega_max = sqrt(2) omega0 of a pair, so Verlet needs dt < 2/omega_max, 1/sqrt(2) of
/// the binary limit (0.449 at e_n = 0.88). Measured (docs/speed-accuracy.md): a soft pile at
/// 12 deg comes to rest at dt/t_c <= 0.4 and is kept stirred by the integrator at 0.5 and 0.6.
inline double dense_stability_limit(double en) { return verlet_stability_limit(en) / std::sqrt(2.0); }

inline double grain_mass(double radius) { return (4.0 / 3.0) * kPi * radius * radius * radius * (6.0 / kPi); }

}  // namespace chute
