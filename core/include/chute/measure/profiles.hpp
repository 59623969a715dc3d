#pragma once
// Time-averaged profiles of a chute flow over the sampling period.
//
// Grid. Vertical profiles use slabs of height dz spanning the whole gap W and length
// Lx; transverse profiles use cells of dy x dz (any x). Cell j covers
// y in [-W/2 + j dy, -W/2 + (j+1) dy) (the outermost cells extend to the walls and
// beyond, so that a grain pressed into a wall is still counted whole); slab k covers
// z in [z_lo + k dz, z_lo + (k+1) dz).
//
// Coarse graining. Every grain (base grains included: they are grains at rest) is
// split over the slabs and cells it overlaps in proportion to its exact intersection
// volume (measure/geometry.hpp), so a grain with a fraction f of its volume in a cell
// contributes f of its volume, f of its mass and f of its momentum there. Hence
//   nu  = (sum of intersection volumes) / (samples * cell volume),
//   v   = momentum / mass,  w = sum m f w / mass,  phi = nu v_x = momentum density / rho_p.
//
// Temperature. T_cc is the mass-weighted variance of v_c around the local mean velocity
// field, not around the bin mean: in each transverse cell the mean is a linear function
// a + b (z - z_cell) + c (y - y_cell), fitted by weighted least squares to all the grain
// velocities (at their centres) that fell in the cell during the sampling period, and T_cc
// is the weighted mean squared residual. A uniform shear therefore adds nothing to T,
// whatever the cell size. The vertical T_cc(z) pools the residuals of all the cells of the
// slab (so the transverse variation of the mean velocity near the sidewalls is removed too).
// With n grain-samples in a cell the estimate is low by a factor (1 - 3/n).
// The paper's definition, T_ij = <v_i v_j> - <v_i><v_j> over the d x W x L_X slab with the
// local gradient subtracted, is T_cc_slab: the weighted variance of v_c over the whole slab
// around a + b (z - z_slab), one linear mean for the slab (the vertical gradient removed, the
// transverse profile of the mean velocity kept in T). Both are whole-period values.
//
// Contacts. N_c is the number of grain–grain contacts (distance < R_i + R_j; base
// grains count as partners) per mobile grain, averaged over the mobile grains of the slab
// with the same volume split; N_c,wall counts sidewall contacts likewise.
//
// Outflow. The mass that crossed the periodic boundary, sum m_i image_x_i over the mobile
// grains, is read at begin and at each sample: Q = dm / (dT W rho_p).
//
// Blocks. The sampling period is cut into `blocks` equal runs of samples (by the planned
// sample count); nu, velocities, rotations, contacts, the transverse v_x and the outflow are
// kept per block so that every derived number gets a block-averaging uncertainty.
// Temperatures are kept for the whole period only.
//
// Lifecycle: begin (entering Phase::sampling) -> sample (on_sample) ... -> finish
// (entering Phase::done). Everything is allocated in begin; a sample allocates nothing
// (except once, lazily, after a restore from a checkpoint).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "chute/engine/simulation.hpp"
#include "chute/run/run_events.hpp"
#include "chute/spec/spec.hpp"

namespace chute::measure {

struct SamplerConfig {
  double W = 10.0;           ///< gap between the sidewalls [d], > 0
  double Lx = 25.3;          ///< periodic length [d], > 0
  double dz = 1.0;           ///< slab height [d], in [0.01, 100]
  double dy = 1.0;           ///< transverse cell width [d], in [0.01, W]; rounded so that W/dy is whole
  int blocks = 10;           ///< blocks for the uncertainties, in [1, 1000]
  std::int64_t expected_samples = 100;  ///< samples planned in the sampling period, >= 1;
                                         ///< samples beyond it join the last block
  /// Bottom of the grid [d]; NaN: the lowest grain bottom at begin, rounded down to a multiple of dz.
  double z_lo = std::numeric_limits<double>::quiet_NaN();
  /// Top of the grid [d]; NaN: the highest grain top at begin plus max(10, a quarter of the
  /// pile height), rounded up to whole slabs. Grains above it are counted as outside.
  double z_hi = std::numeric_limits<double>::quiet_NaN();
};

/// The sampler configuration of a validated spec: W, Lx, dz, dy from it, 10 blocks, and the
/// planned sample count t_sample / (every * dt).
SamplerConfig sampler_config(const Spec& spec);

/// Profiles of one averaging period (the whole sampling period or one block).
/// Arrays are indexed by slab k (vertical) or by k * ny + j (transverse). Velocity-like
/// entries are NaN where the slab or cell held no grain.
struct ProfileData {
  std::int64_t samples = 0;
  double duration = 0;       ///< simulated time covered [sqrt(d/g)]
  std::vector<double> z;     ///< slab centres [d]
  std::vector<double> y;     ///< transverse cell centres [d]
  // vertical
  std::vector<double> nu, vx, vy, vz, wx, wy, wz, Nc, Nc_wall, phi;
  std::vector<double> mass;  ///< mean mass per slab and sample [m]
  std::vector<double> Txx, Tyy, Tzz, T;  ///< [gd]; whole period only (empty for a block)
  std::vector<double> Txx_slab, Tyy_slab, Tzz_slab, T_slab;  ///< the paper's [gd]; whole period only
  // transverse
  std::vector<double> t_nu, t_vx, t_mass;  ///< every period
  std::vector<double> t_T, t_wz;           ///< whole period only
  std::vector<double> t_Txx, t_Tyy, t_Tzz; ///< [gd] per cell around its linear mean; whole period only
  double q_star = std::numeric_limits<double>::quiet_NaN();  ///< from the boundary crossings
  double q_star_integral = std::numeric_limits<double>::quiet_NaN();  ///< sum_k phi_k dz
  double outside_fraction = 0;  ///< share of the grain volume that fell outside the grid
};

class ProfileSampler : public RunObserver, public Checkpointable {
 public:
  explicit ProfileSampler(SamplerConfig config);

  void on_phase(Phase p, const Simulation& sim) override;
  void on_sample(const Simulation& sim) override { sample(sim); }

  /// Fixes the grid, allocates the accumulators and reads the outflow origin.
  void begin(const Simulation& sim);
  /// Adds the current state (the sampler must have begun and not finished).
  void sample(const Simulation& sim);
  /// Ends the sampling period; later samples are refused.
  void finish();

  bool begun() const { return begun_ != 0; }
  bool finished() const { return finished_ != 0; }
  std::int64_t samples() const { return samples_; }
  int blocks() const { return static_cast<int>(blocks_); }
  int slabs() const { return static_cast<int>(nz_); }
  int cells_y() const { return static_cast<int>(ny_); }
  double z_lo() const { return grid_[0]; }
  double dz() const { return grid_[1]; }
  double dy() const { return grid_[2]; }
  const SamplerConfig& config() const { return cfg_; }

  /// Profiles of block b (0 <= b < blocks()), or of the whole period for b = -1.
  ProfileData profiles(int block = -1) const;

  // --- checkpoint ---
  /// The accumulators. To restore: assign each saved array to *data (any size),
  /// set every counter, then call restored().
  std::vector<StateArray> state_arrays() override;
  std::vector<StateInt> state_counters() override;
  /// Checks that restored arrays and counters agree; throws std::runtime_error if not.
  void restored() override;

 private:
  void sample_grain(std::size_t i, const Particles& p, std::size_t b);
  void accumulate_transverse(std::size_t cell, std::size_t b, double w, double zeta, double eta,
                             double vx, double vy, double vz, double wz, double vol);
  std::size_t block_of(std::int64_t s) const;

  SamplerConfig cfg_;
  // counters (int64 so that they can be checkpointed generically)
  std::int64_t samples_ = 0;
  std::int64_t begun_ = 0;
  std::int64_t finished_ = 0;
  std::int64_t nz_ = 0;
  std::int64_t ny_ = 0;
  std::int64_t blocks_ = 0;
  std::int64_t expected_ = 0;

  // accumulators
  std::vector<double> grid_;       // z_lo, dz, dy, W, Lx
  std::vector<double> vert_;       // [block][slab][kVertFields]
  std::vector<double> trans_;      // [cell][kTransFields], whole period
  std::vector<double> trans_blk_;  // [block][cell][2]: mass, momentum x
  std::vector<double> outflow_;    // t0, M0, then per block: t_end, M_end, samples
  std::vector<double> outside_;    // volume below, volume above the grid; grain volume sum

  // scratch (not state)
  std::vector<double> zb_;         // sphere volume below each slab boundary of one grain
  std::vector<double> ecorner_;    // volume below each (y, z) corner of one grain
  std::vector<double> ybound_;     // y of each cell boundary of one grain
  std::vector<std::int32_t> contacts_, wall_contacts_;
};

}  // namespace chute::measure
