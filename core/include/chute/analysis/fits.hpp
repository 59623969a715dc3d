#pragma once
// The paper's fitted scalars, from time-averaged profiles (sections 4 and 5 of
// confined-granular-surface-flows-part1).
//
// Frame. Inputs are in the simulation frame: z upward from the base [d], y across the
// gap, y = 0 midway between the sidewalls. The paper's depth is zeta = z0 - z (positive
// downward, zero where nu = nu0/2). All numbers are in reduced units (d, sqrt(d/g), m).
//
// Fits, on one averaging period:
//  - nu0, z0, l: nu(z) = nu0/2 [1 + tanh(2 (z0 - z)/l)], Levenberg–Marquardt on the slabs
//    above z_lo + base_exclusion;
//  - V_max: the largest v_x (running mean over about 1 d) among slabs with nu >= dilute_cut nu0;
//  - gamma-dot and the inflection point: at every slab, a weighted cubic fit of v_x over
//    z +- max(1 d, l/4, 2.5 dz) gives the local slope dv_x/dz; gamma-dot is the largest
//    (refined by a parabola through the neighbouring slopes), found among slabs with
//    nu >= dilute_cut nu0. v_i is v_x there;
//  - h: the tangent v_i + gamma-dot (z - z_i) meets v = 0 at depth zeta*; h = zeta* + l/2;
//  - lambda: v_x ~ exp(-zeta/lambda) fitted (weighted least squares of ln v_x) from depth l
//    downward, over the contiguous slabs where v_x > 2 sigma(v_x), down to base_exclusion;
//  - v_s, Delta_vx: the transverse v_x averaged (mass-weighted) over slabs with depth in
//    [-l/2, l/2], fitted by v(y) = v_c - (v_c - v_s) (cosh(y/D) - 1)/(cosh(W/2D) - 1)
//    (variable projection: linear in v_c, v_s, a bounded 1-D search in W/2D). A profile no
//    more curved than a parabola gives v_s but no Delta_vx (it is then >> W/2);
//  - regime: II when l/W >= 1 (the paper's theta_c is where l/W ~ 1), else I;
//
// The paper's own estimators, beside chute's (docs/results.md says which is which):
//  - V_at_minus_half_l: v_x at depth -l/2 (linear between slab centres), which the paper
//    gives as V_max's approximate location; V_max itself is its "strict maximum or plateau";
//  - nu0_interior: nu0 of the same tanh fit on the volume fraction of the cells whose centres
//    lie more than 2 d from both walls (nu_interior), free of the wall layers;
//  - Nc_plateau (Nc_plateau_with_walls): mass-weighted mean Nc (Nc + Nc_wall) of the slabs
//    deeper than 2 l, where N_c has stopped rising; depth_Nc_half: the depth where Nc, coming
//    down from the surface, first reaches Nc_plateau / 2 (linear between slabs);
//  - nu_kink, Nc_kink: ln Nc against nu fitted by two straight lines meeting at nu_kink
//    (least squares, every slab with Nc > 0 and nu >= dilute_cut nu0 weighted alike, at least
//    3 slabs each side), Nc_kink = Nc on the fit there;
//  - flux_outside_flowing_zone: 1 - (sum of phi dz over depths [-l/2, l/2], partial slabs by
//    their overlap) / (sum of phi dz);
//  - lambda_equal_weights: like lambda (same slabs: depth >= l, contiguous, v_x > 2 sigma) but
//    every slab weighted alike, so that the deep decades count as much as the slabs next to
//    the buffer zone;
//  - v_s_over_V_max: v_s / V_max;
//  - Delta_vx is null when ill-conditioned: its block standard error above half its value.
//  - kappa = gamma-dot d / sqrt(gW), V_max / (sqrt(gW) l/d).
//
// Uncertainties: the same pipeline is run on each block (its own tanh fit, inflection, ...;
// the lambda slab window and the transverse depth band are those of the whole period), and
// the uncertainty is the standard error of the block values, sqrt(sum (a_b - mean)^2 /
// (B (B - 1))), from the B >= 3 blocks where the estimate exists. A value that cannot be
// had is NaN with a reason; an uncertainty that cannot be had is NaN with a reason.
#include <limits>
#include <string>
#include <vector>

namespace chute::analysis {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// One estimated number: value, statistical uncertainty, unit; or the reason it is missing.
struct Scalar {
  double value = kNaN;
  double uncertainty = kNaN;
  std::string unit;
  std::string reason;              ///< why value is NaN (empty when it is finite)
  std::string uncertainty_reason;  ///< why uncertainty is NaN (empty when it is finite)
  int blocks = 0;                  ///< blocks whose estimate entered the uncertainty
  bool ok() const { return value == value; }
};

/// Vertical profile of one averaging period. Slab centres ascending.
struct FlowProfile {
  std::vector<double> z;     ///< slab centres [d]
  std::vector<double> nu;    ///< volume fraction, 0 in empty slabs
  std::vector<double> vx;    ///< mean streamwise velocity [sqrt(gd)], NaN where no mass
  std::vector<double> wy;    ///< mean angular velocity about y [sqrt(g/d)], NaN where no mass
  std::vector<double> Nc;    ///< contacts per mobile grain, NaN where none
  std::vector<double> mass;  ///< mass per slab (any constant factor), the fits' weights
  std::vector<double> Nc_wall;      ///< sidewall contacts per mobile grain (may be empty)
  std::vector<double> nu_interior;  ///< nu of the cells > 2 d from the walls (may be empty)
  std::vector<double> phi;          ///< flux density nu v_x [sqrt(gd)] (may be empty)
};

/// Transverse v_x of one averaging period, cells [k * ny + j].
struct SidewallProfile {
  std::vector<double> y;     ///< cell centres [d], ascending
  std::vector<double> z;     ///< slab centres [d], the FlowProfile's
  std::vector<double> mass;  ///< mass per cell (any constant factor)
  std::vector<double> vx;    ///< [sqrt(gd)], NaN where no mass
};

struct AnalysisOptions {
  double base_exclusion = 3.0;  ///< slabs centred below z[0] - dz/2 + this are left out of the fits [d], >= 0
  double dilute_cut = 0.05;     ///< slabs with nu < dilute_cut nu0 are left out of V_max and gamma-dot, in [0, 1)
};

// --- single fits (one period) ---

struct TanhFit {
  bool ok = false;
  double nu0 = kNaN, z0 = kNaN, l = kNaN;
  std::string reason;
};
/// nu = nu0/2 [1 + tanh(2 (z0 - z)/l)] on the slabs with z >= z_min.
TanhFit fit_volume_fraction(const std::vector<double>& z, const std::vector<double>& nu, double z_min);

struct ShearFit {
  bool ok = false;
  double gammadot = kNaN;  ///< largest dv_x/dz [sqrt(g/d)]
  double z_i = kNaN;       ///< its height [d]
  double v_i = kNaN;       ///< v_x there [sqrt(gd)]
  std::string reason;
};
/// Local cubic slopes of v_x over z +- half_window; the search runs over slabs with use[k] true.
ShearFit fit_inflection(const std::vector<double>& z, const std::vector<double>& vx,
                        const std::vector<double>& weight, const std::vector<bool>& use,
                        double half_window);

struct CreepFit {
  bool ok = false;
  double lambda = kNaN;     ///< decay length [d]
  double ln_v_ref = kNaN;   ///< ln v_x at z_ref from the fit
  double z_ref = kNaN;      ///< [d]
  double z_top = kNaN, z_bottom = kNaN;  ///< slab centres fitted [d]
  std::vector<int> slabs;   ///< slabs used
  std::string reason;
};
/// ln v_x = ln v_ref + (z - z_ref)/lambda over the given slabs (those with v_x <= 0 dropped);
/// sigma (same length as vx, or empty) weights each point by (v_x/sigma)^2.
CreepFit fit_creep(const std::vector<double>& z, const std::vector<double>& vx,
                   const std::vector<double>& sigma, const std::vector<int>& slabs);

struct CoshFit {
  bool ok = false;
  double v_c = kNaN;      ///< centre velocity [sqrt(gd)]
  double v_s = kNaN;      ///< sliding velocity at y = +-W/2 [sqrt(gd)]; NaN when the fit
                          ///< would extrapolate it far beyond the outermost cell
  double delta = kNaN;    ///< Delta_vx [d]; NaN when the profile is no more curved than a parabola
  std::string v_s_reason;
  std::string delta_reason;
  std::string reason;
};
/// v(y) = v_c - (v_c - v_s) (cosh(y/D) - 1)/(cosh(W/2D) - 1), weighted least squares.
CoshFit fit_sidewall(const std::vector<double>& y, const std::vector<double>& vx,
                     const std::vector<double>& weight, double W);

// --- the whole analysis ---

struct FlowScalars {
  Scalar nu0, z0, l, h, V_max, gammadot, depth_inflection, v_inflection, lambda;
  Scalar v_s, v_centre, Delta_vx, kappa, V_max_scaled, l_over_W, h_over_l;
  Scalar Nc_creep, wy_over_half_gammadot;
  Scalar V_at_minus_half_l, nu0_interior, Nc_plateau, Nc_plateau_with_walls, depth_Nc_half;
  Scalar nu_kink, Nc_kink, flux_outside_flowing_zone, lambda_equal_weights, v_s_over_V_max;
  std::string regime;         ///< "I", "II", or empty with regime_reason
  std::string regime_reason;

  // whole-period fits, for plots and fit curves
  TanhFit tanh;
  ShearFit shear;
  CreepFit creep;
  CoshFit cosh;
  std::vector<double> band_y, band_vx;   ///< transverse v_x averaged over the band
  double band_z_lo = kNaN, band_z_hi = kNaN;  ///< the band's heights [d]
};

/// Fits the whole period and each block; blocks may be empty (no uncertainties then).
FlowScalars analyse_flow(const FlowProfile& total, const std::vector<FlowProfile>& blocks,
                         const SidewallProfile& side_total,
                         const std::vector<SidewallProfile>& side_blocks, double W,
                         const AnalysisOptions& options = {});

struct KinkFit {
  bool ok = false;
  double x_kink = kNaN, y_kink = kNaN;  ///< where the two lines meet
  double slope_below = kNaN, slope_above = kNaN;
  std::string reason;
};
/// y against x fitted by two straight lines meeting at x_kink (continuous, unweighted least
/// squares, x_kink searched between the points so that each side has >= 3 of them).
KinkFit fit_kink(const std::vector<double>& x, const std::vector<double>& y);

/// Savitzky–Golay smoothing: each point replaced by the least-squares polynomial of `degree`
/// over the `window` points centred on it (window odd, > degree); within half a window of
/// either end, the polynomial of the first (last) full window evaluated there. Non-finite
/// entries are left out of the fits. A series shorter than the window is fitted whole.
std::vector<double> savitzky_golay(const std::vector<double>& v, int window, int degree);

struct WallLayer {
  bool ok = false;
  double delta = kNaN;                  ///< mean of the two walls' thicknesses [d]
  double nu_wall = kNaN, nu_centre = kNaN;
  std::string reason;
};
/// The sidewall layer of a transverse volume-fraction profile (cell centres y ascending,
/// walls at +-W/2): nu smoothed by Savitzky–Golay (window 4 d, degree 3, as the paper); from
/// each wall, the distance to the first point where the smoothed nu has risen 90% of the way
/// from its value at the wall-most point to its value at the centre (mean of the one or two
/// points nearest y = 0), measured from the wall plane; the mean over the two walls.
WallLayer fit_wall_layer(const std::vector<double>& y, const std::vector<double>& nu, double W);

/// The exponent chi of T_xx ~ gamma-dot^chi (the paper's fig. 15) over the slabs with
/// z_lo <= z <= z_hi: gamma-dot = dv_x/dz by central differences, then the least-squares
/// slope of ln T_xx against ln gamma-dot over the slabs where both are positive and finite.
/// The uncertainty is the slope's standard error from the scatter about the line (the
/// temperatures are accumulated over the whole period only, so there is no block estimate);
/// fewer than 4 usable slabs give NaN with the reason.
Scalar fit_temperature_exponent(const std::vector<double>& z, const std::vector<double>& vx,
                                const std::vector<double>& Txx, double z_lo, double z_hi);

/// v at height zq by linear interpolation between the finite entries around it (NaN outside).
double interpolate(const std::vector<double>& z, const std::vector<double>& v, double zq);

/// Standard error of the mean of the finite entries of a (NaN if fewer than 2).
double block_standard_error(const std::vector<double>& a);

}  // namespace chute::analysis
