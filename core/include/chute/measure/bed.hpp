#pragma once
// The bed at one instant, cheaply: the two numbers the steady test watches besides the
// kinetic energy and the outflow (the paper, section 2: that test alone is blind to the slow
// evolution of the creeping zone).
//
// The mobile grains are coarse-grained onto slabs of height 1 d from z = 0 (exact
// sphere–slab volumes, measure/geometry.hpp) over the whole width W and length L_X:
//   z0        the paper's origin of depth, the height where the volume fraction is half
//             its maximal value: nu_max is the largest slab value at least kFloorMargin above
//             the floor (the base's layering below is left out), z0 the topmost crossing of
//             nu_max/2, linear between slab centres;
//   nu_creep  the mean volume fraction of the slabs whose centres lie from kFloorMargin
//             above the floor up to z0/2: the lower half of the bed, below the flowing layer
//             wherever the bed is deeper than about twice the flowing layer; NaN when no
//             slab lies there (a bed shallower than about 2 kFloorMargin + 1 d).
// One pass over the grains and one over the slabs: O(N), no allocation after construction.
// Grains above the grid's top (the dilute gas) are left out.
#include <cstddef>
#include <span>
#include <vector>

#include "chute/engine/particles.hpp"
#include "chute/spec/spec.hpp"

namespace chute::measure {

struct BedMeasure {
  double z0;        ///< [d], NaN with no grain on the grid
  double nu_creep;  ///< [1], NaN when the band holds no slab
};

class BedProbe {
 public:
  static constexpr double kFloorMargin = 3.0;  ///< [d] above z = 0: the band's and nu_max's lowest slab centre

  /// Slabs [k, k+1) d for k = 0 .. slabs-1 across a gap W and a periodic length Lx.
  BedProbe(double W, double Lx, std::size_t slabs);
  /// The grid for a spec's scene: three times the bed's depth at volume fraction 0.6 (every
  /// grain counted at the largest diameter) plus 20 d, which holds the bed and the flowing
  /// layer at any angle.
  static BedProbe for_spec(const Spec& spec);

  BedMeasure measure(const Particles& p);
  /// The slab volume fractions of the last measure().
  std::span<const double> nu() const { return nu_; }

 private:
  double slab_volume_;
  std::vector<double> nu_;
};

}  // namespace chute::measure
