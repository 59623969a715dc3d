#pragma once
// Normal spring–dashpot law: F_n = (k_n delta - gamma_n v_n) n.
//
// delta  overlap R_i + R_j - |r_ij| [d], > 0 in contact
// vn     v_ij . n [sqrt(gd)], n = (r_i - r_j)/|r_i - r_j| (negative on approach)
// Returns the signed magnitude along n of the force on i [mg]; it can be
// slightly attractive at the end of a contact, as the linear model prescribes.

namespace chute::contact {

inline double normal_force(double kn, double gamma_n, double delta, double vn) {
  return kn * delta - gamma_n * vn;
}

}  // namespace chute::contact
