#pragma once
// The job spec: one chute flow. Every field is optional; defaults are the paper's set-up.
// JSON field names are part of the public interface (see docs/spec.md).
#include <algorithm>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace chute {

struct GeometrySpec {
  double W = 10.0;                  ///< gap between the sidewalls [d], > 1 + polydispersity
  double Lx = 25.3;                 ///< periodic length [d]
  std::optional<std::int64_t> N;    ///< mobile grains; default: a bed about 40 d deep
  double polydispersity = 0.2;      ///< diameters uniform in [1 - p, 1 + p], 0 <= p < 1
  /// The bumpy base: "poured" (the paper's: grains rained onto z = 0, those touching it
  /// glued; a random base, deterministic from the seed) or "lattice" (a jittered triangular
  /// lattice, the only base before this field existed). See scene/chute.hpp.
  std::string base = "poured";
};

struct MaterialSpec {
  double kn = 5.6e6;                ///< normal stiffness [mg/d]
  double kt_over_kn = 2.0 / 7.0;    ///< k_t / k_n
  double en = 0.88;                 ///< normal restitution, (0, 1]
  double mu_gg = 0.5;               ///< grain–grain friction
  double mu_gw = 0.5;               ///< grain–sidewall friction
};

struct ProtocolSpec {
  double theta_start = 70.0;        ///< spin-up angle [deg], (0, 90)
  double t_start = 100.0;           ///< spin-up duration [sqrt(d/g)]
  double theta = 50.0;              ///< target angle [deg], (0, 90)
  double t_transient_max = 2000.0;  ///< transient budget [sqrt(d/g)]
  double t_sample = 200.0;          ///< sampling period [sqrt(d/g)]
  double steady_window = 20.0;      ///< window of the steady-state test [sqrt(d/g)]
  double steady_tol = 0.05;         ///< relative tolerance of the steady-state test
  double jam_ke = 1e-5;             ///< kinetic energy per grain below which the pile is jammed [mgd]
  /// The steady test also watches the bed (the paper: kinetic energy alone is blind to the
  /// slow evolution of the creeping zone): z0 and the creeping zone's volume fraction, taken
  /// at every diagnostic point (measure/bed.hpp), must each drift by less than their
  /// tolerance between the two windows. A stored spec without the field is a run from
  /// before it existed and keeps its test (false); a spec typed without it gets true.
  bool watch_bed = true;
  double bed_z0_tol = 0.25;         ///< largest drift of the windows' mean z0 [d], > 0
  double bed_nu_tol = 0.005;        ///< largest drift of the windows' mean creeping-zone nu [1], > 0
};

struct NumericsSpec {
  /// "explicit": the values as given (or defaulted); "auto": material.kn, dt_over_tc and
  /// geometry.Lx, where the spec leaves them out, are the cheapest that the speed–accuracy
  /// sweep found to keep Q*, l and nu0 within `tolerance` (see auto_numerics).
  std::string model = "explicit";
  double tolerance = 0.05;          ///< relative accuracy asked of the auto model, in (0, 1)
  double dt_over_tc = 0.05;         ///< dt in units of the shortest contact duration
  double skin = 0.2;                ///< Verlet skin [d]
  int threads = 0;                  ///< 0: all cores
  std::optional<std::uint64_t> max_steps;  ///< cap on the total number of steps
};

struct SamplingSpec {
  double dz = 1.0;                  ///< slab height of the vertical profiles [d]
  double dy = 1.0;                  ///< cell width of the transverse profiles [d]
  int every = 50;                   ///< steps between samples
  int snapshot_every = 0;           ///< steps between trajectory frames (chute/io/trajectory.hpp); 0: none
};

struct CheckpointSpec {
  double every_t = 10.0;            ///< simulated time between checkpoints [sqrt(d/g)], > 0
  double every_wall_s = 600.0;      ///< wall-clock time between checkpoints [s], > 0
  int keep = 3;                     ///< newest checkpoints kept in the directory, >= 1
};

struct Spec {
  std::string name = "chute";
  std::uint64_t seed = 1;
  GeometrySpec geometry;
  MaterialSpec material;
  ProtocolSpec protocol;
  NumericsSpec numerics;
  SamplingSpec sampling;
  CheckpointSpec checkpoint;
};

/// A spec that cannot run: names the field (dotted path) and the reason.
class SpecError : public std::runtime_error {
 public:
  SpecError(std::string field, const std::string& reason)
      : std::runtime_error(field + ": " + reason), field_(std::move(field)), reason_(reason) {}
  const std::string& field() const { return field_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string field_;
  std::string reason_;
};

/// The settings numerics.model = "auto" picks for a tolerance, with the evidence: the
/// errors of Q*, l and nu0 the macroscopic sweep measured for them against its reference
/// (docs/speed-accuracy.md), and the measured speed-up over the paper's settings.
struct AutoNumerics {
  double kn;             ///< [mg/d]
  double dt_over_tc;
  double Lx_over_W;      ///< L_X = Lx_over_W x W, kept within [10, 25.3] d; 0: the paper's 25.3
  double skin;           ///< [d]: cost only (the neighbour list is exact at any skin)
  double tolerance_met;  ///< the accuracy the sweep can vouch for: the larger of the measured
                         ///< error (+ one standard error) and the run-to-run scatter
  double speedup;        ///< CPU time per simulated time of the paper's settings over these
  const char* evidence;  ///< the sweep point that measured them
  double Lx(double W) const { return Lx_over_W > 0 ? std::clamp(Lx_over_W * W, 10.0, 25.3) : 25.3; }
};
/// The cheapest measured settings that meet `tolerance`; the paper's settings (speed-up
/// 1) when none does.
AutoNumerics auto_numerics(double tolerance);

/// Parses and validates a JSON spec; throws SpecError.
Spec parse_spec(const std::string& json_text);
/// Parses a canonical spec this program stored (a job's spec, a checkpoint's, a run
/// directory's): like parse_spec, except that an omitted geometry.base is the lattice and an
/// omitted protocol.watch_bed is false (the steady test before the bed was watched). The
/// canonical form leaves a lattice base out, so that every spec written before the field
/// existed keeps its text and its identity (hash, job id); a document typed by a user
/// without the field gets the paper's poured base.
Spec parse_stored_spec(const std::string& json_text);
/// Checks every value; throws SpecError for the first bad field.
void validate(const Spec& spec);
/// The spec as canonical JSON with every default filled in.
std::string spec_to_json(const Spec& spec);

// Quantities derived from a spec.
double smallest_contact_duration(const Spec& spec);  ///< t_c of the two smallest grains
double time_step(const Spec& spec);                  ///< dt = dt_over_tc * t_c
std::int64_t default_grain_count(const GeometrySpec& g);
/// Base grains of the lattice base (geometry.base "lattice"); also the bound used by
/// validate() for either base (a poured base holds about as many). The exact count of a
/// poured base is chute::base_grain_count(const Spec&) in scene/chute.hpp.
std::int64_t base_grain_count(const GeometrySpec& g);
int base_columns(const GeometrySpec& g);  ///< base grains along x
int base_rows(const GeometrySpec& g);     ///< rows of base grains across the gap
std::int64_t grain_count(const Spec& spec);
int resolved_threads(const Spec& spec);

}  // namespace chute
