#include "chute/measure/bed.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chute/measure/geometry.hpp"

namespace chute::measure {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

BedProbe::BedProbe(double W, double Lx, std::size_t slabs) : slab_volume_(W * Lx), nu_(slabs, 0.0) {
  if (!(W > 0) || !(Lx > 0)) throw std::invalid_argument("bed probe: W and Lx must be > 0");
  if (slabs < 1) throw std::invalid_argument("bed probe: at least one slab");
}

BedProbe BedProbe::for_spec(const Spec& spec) {
  const GeometrySpec& g = spec.geometry;
  // every grain counted at the largest diameter: a grid a little taller than needed
  const double largest = std::acos(-1.0) / 6.0 * std::pow(1.0 + g.polydispersity, 3);
  const double depth = static_cast<double>(grain_count(spec)) * largest / (0.6 * g.W * g.Lx);
  return BedProbe(g.W, g.Lx, static_cast<std::size_t>(std::ceil(3.0 * depth + 20.0)));
}

BedMeasure BedProbe::measure(const Particles& p) {
  std::fill(nu_.begin(), nu_.end(), 0.0);
  const double top = static_cast<double>(nu_.size());
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    const double z = p.z[i], r = p.radius[i];
    if (!(z + r > 0.0) || !(z - r < top)) continue;
    const auto k0 = static_cast<std::size_t>(std::max(0.0, std::floor(z - r)));
    const auto k1 = static_cast<std::size_t>(std::min(top - 1.0, std::floor(z + r)));
    for (std::size_t k = k0; k <= k1; ++k) {
      nu_[k] += sphere_slab_volume(r, z, static_cast<double>(k), static_cast<double>(k + 1));
    }
  }
  const std::size_t n = nu_.size();
  // the lowest slab whose centre lies kFloorMargin above the floor
  const auto first = static_cast<std::size_t>(std::ceil(kFloorMargin - 0.5));
  double nu_max = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    nu_[k] /= slab_volume_;
    if (k >= first) nu_max = std::max(nu_max, nu_[k]);
  }
  BedMeasure m{kNaN, kNaN};
  if (!(nu_max > 0.0)) return m;
  const double half = 0.5 * nu_max;
  std::size_t k = n - 1;
  while (nu_[k] < half) --k;  // stops at the slab of nu_max at the latest
  m.z0 = k + 1 < n ? k + 0.5 + (nu_[k] - half) / (nu_[k] - nu_[k + 1]) : k + 0.5;
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t j = first; j < n && j + 0.5 <= 0.5 * m.z0; ++j) {
    sum += nu_[j];
    ++count;
  }
  if (count > 0) m.nu_creep = sum / static_cast<double>(count);
  return m;
}

}  // namespace chute::measure
