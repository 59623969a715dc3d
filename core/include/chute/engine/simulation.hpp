#pragma once
// The DEM engine: velocity-Verlet integration of translation and rotation,
// grain–grain and grain–sidewall spring–dashpot contacts with tangential history.
//
// One step is: kick (half) -> drift -> rebuild the neighbour list if two grains may have
// closed the skin between them -> forces -> kick (half). Work is split into a fixed number of
// partitions (the thread count); each writes forces into its own buffer and the
// buffers are summed in partition order, so a run is bit-reproducible for a
// given partition count whatever the OpenMP scheduling. On several threads, run(n)
// keeps one team of threads for all n steps: each thread drifts and then finishes the
// grains of its own partitions, and the threads meet three times a step at a spin barrier
// (core/src/engine/spin_barrier.hpp), not at OpenMP's. The arithmetic runs on
// one, two (SSE2) or four (AVX2, where the CPU has it) grains or contacts at a
// time, each lane rounding as the one-lane code does: the same bits either way.
#include <cstdint>
#include <vector>

#include "chute/engine/box.hpp"
#include "chute/engine/material.hpp"
#include "chute/engine/neighbours.hpp"
#include "chute/engine/particles.hpp"
#include "chute/engine/vec3.hpp"

namespace chute {

namespace detail {
class SpinBarrier;
}

struct EngineParams {
  Material material;
  Box box;
  Vec3 gravity{0, 0, -1};  ///< [g]
  double dt = 1e-5;        ///< time step [sqrt(d/g)]
  double skin = 0.2;       ///< Verlet skin [d]
  int threads = 1;         ///< partitions and OpenMP threads, >= 1
  /// The contact law four contacts at a time where the CPU has AVX2 (the same bits as two at
  /// a time; false forces two, for comparing them).
  bool wide_lanes = true;
};

/// Contact history of each grain with the two sidewalls (y = -W/2 and y = +W/2).
struct WallHistory {
  GrainVector<double> lo_x, lo_y, lo_z, hi_x, hi_y, hi_z;
};

/// The grain–grain contact history and the neighbour list that orders it (field meanings
/// as in NeighbourList; what NeighbourList derives from them is not state).
struct ContactState {
  std::vector<std::uint32_t> offset;         ///< n + 1 entries
  std::vector<std::uint32_t> partner;        ///< one per pair slot
  std::vector<double> xi_x, xi_y, xi_z;      ///< tangential spring per pair slot [d]
  GrainVector<double> ref_x, ref_y, ref_z;   ///< positions at the last build [d]
  std::vector<std::size_t> part_begin;       ///< threads + 1 entries
  double skin = 0;                           ///< [d]
  std::uint64_t builds = 0;                  ///< rebuilds since the start
};

/// Everything of the engine that decides how it continues: Simulation::export_state and
/// Simulation::restore are the only way in or out. Not state (rebuilt or recomputed before
/// use): the neighbour list's cell grid and scratch, the packed copies and per-partition
/// force buffers, the largest displacement since the last build.
struct EngineState {
  Particles particles;       ///< including forces and torques (the next half kick uses them)
  ContactState contacts;
  WallHistory walls;         ///< per-grain springs with the two sidewalls [d]
  double time = 0;           ///< [sqrt(d/g)]
  std::uint64_t step = 0;
  Vec3 gravity{0, 0, -1};    ///< [g]
  double engine_dt = 0;      ///< the engine's time step [sqrt(d/g)]
  double kn = 0;             ///< the engine's normal stiffness [mg/d]
  int threads = 1;           ///< partitions (bit-identity needs the same count)
  std::size_t touching = 0;  ///< grain–grain contacts at the last force evaluation
};

class Simulation {
 public:
  Simulation(Particles particles, EngineParams params);

  void step() { run(1); }
  /// Runs `steps` steps; on several threads in one parallel region (the same bits as
  /// `steps` calls of step(), with less synchronisation).
  void run(std::uint64_t steps);

  const Particles& particles() const { return p_; }
  const EngineParams& params() const { return params_; }
  const NeighbourList& neighbours() const { return nl_; }
  const WallHistory& wall_history() const { return wall_; }

  /// A copy of the state (chute/io/checkpoint.hpp writes it to a file).
  EngineState export_state() const;
  /// Replaces the state by `s`, of the same grains: particles, contact history and list,
  /// sidewall springs, clock, gravity, time step, stiffness and partition count. A list built
  /// with another skin than this engine's is rebuilt at the next step (springs carried over).
  /// Throws std::invalid_argument when the grain count or the partitions do not fit. Copies
  /// into the arrays already held, so a state of the same sizes restores without allocating.
  void restore(const EngineState& s);

  void set_gravity(Vec3 g) { params_.gravity = g; }
  /// Changes the normal stiffness (k_t follows through kt_over_kn); for stiffness ramps.
  void set_stiffness(double kn);
  /// Changes the time step (positions and velocities stay consistent: Verlet kicks use the new dt).
  void set_dt(double dt);
  /// Changes the Verlet skin; the list is rebuilt for it at the next step.
  void set_skin(double skin);
  double time() const { return time_; }
  std::uint64_t step_count() const { return step_; }
  /// Starts the clock afresh at step 0, t = 0, and the outflow count with it (a run begun
  /// from another run's state).
  void restart_clock();

  /// Translational plus rotational kinetic energy of the mobile grains [mgd].
  double kinetic_energy() const;
  /// Net mass carried downstream through the periodic boundary since the start [m].
  double outflow_mass() const;
  /// Grains or contacts the arithmetic handles at a time: 4 (AVX2), 2 (SSE2) or 1. The
  /// results do not depend on it.
  int lanes() const;
  /// Number of grain–grain pairs in contact at the last force evaluation.
  std::size_t contacts() const { return contacts_; }

  /// Overlap statistics of the grain–grain contacts now: deepest pair and mean overlap [d].
  struct OverlapStats {
    double max = 0, mean = 0;
    std::size_t i = 0, j = 0, contacts = 0;
  };
  OverlapStats overlaps() const;

  /// Rebuilds the neighbour list and recomputes the forces for the current positions
  /// (after a restore of a state edited by hand).
  void refresh_forces();

 private:
  /// Changes the partition and thread count; the neighbour list's partitions must then be
  /// rebuilt or restored for the same count.
  void set_threads(int threads);
  // Packed copies of what the pair loop reads of a partner j (one cache line each),
  // refreshed from the particle arrays every step, and per-partition force buffers.
  // Between force evaluations every buffer is all zero: whoever sums an entry resets it.
  struct alignas(32) PosRad { double x, y, z, r; };
  struct alignas(64) Motion { double vx, vy, vz, wx, wy, wz, m, pad; };
  struct alignas(64) Load { double fx, fy, fz, tx, ty, tz, pad0, pad1; };

  void pack_all() { pack(0, p_.n); }
  /// Refreshes the packed copies of grains [lo, hi) from the particle arrays.
  void pack(std::size_t lo, std::size_t hi);
  /// Whether a grain moved by sqrt(disp2) since the last build calls for a new list.
  bool beyond_half_skin(double disp2) const { return disp2 > half_skin2(); }
  /// (skin/2)^2, the squared displacement a list allows a grain against a common shift.
  double half_skin2() const {
    const double half_skin = 0.5 * params_.skin;
    return half_skin * half_skin;
  }
  /// Whether the neighbour list still holds every touching pair although a grain moved by
  /// more than half the skin: true while every displacement since the last build lies within
  /// half the skin of one common shift (the middle of their range). Called by every thread of
  /// a team (which it synchronises) with the team's `barrier`, or by one alone with none.
  bool list_holds(int tid, int nth, detail::SpinBarrier* barrier);
  /// One step on one thread.
  void step_alone();
  /// One step, called by each of the `nth` threads of a team.
  void step_in_team(int tid, int nth, detail::SpinBarrier& barrier);
  /// Opening half kick and drift of the mobile grains of the partitions thread `tid` of
  /// `nth` runs; returns their largest squared displacement since the last neighbour build.
  double kick_and_drift(int tid, int nth);
  /// The same for mobile grains [lo, hi), with thread `tid`'s scratch.
  double kick_drift_range(std::size_t lo, std::size_t hi, int tid);
  /// Opening half kick and drift of mobile grain i alone; returns its squared
  /// displacement since the last neighbour build.
  double kick_drift_one(std::size_t i);
  /// Forces for the current positions; with `kick`, also the closing half kick.
  void forces(bool kick);
  /// The same, called by each thread of a team; sums no contact count.
  void forces_in_team(bool kick, int tid, int nth, detail::SpinBarrier& barrier);
  /// Partition `part`'s grain–grain contacts (pair_forces for its kind); returns how many touch.
  std::size_t partition_forces(int part, bool kick);
  /// Throws unless the neighbour list's partitions are indexed for this thread count.
  void require_partitions() const;
  /// Grain–grain contacts of partition `part`, added into its buffer `load`. A grain
  /// that no earlier partition adds to is finished as soon as its row is done; with
  /// `kAllOwn` (partition 0, or one that no earlier partition adds to) that is every grain.
  /// With `kGroups` (AVX2), grains are finished four at a time after each stretch of the list.
  template <bool kAllOwn, bool kGroups>
  std::size_t pair_forces(int part, Load* load, bool kick);
  /// pair_forces for partition `part` into its own buffer, four-lane finishing where it runs.
  template <bool kAllOwn>
  std::size_t pair_forces_of(int part, bool kick);
  /// Whether no earlier partition adds to partition `part`'s grains.
  bool own_rows(int part) const {
    return nl_.shared_begin[static_cast<std::size_t>(part)] == nl_.shared_begin[static_cast<std::size_t>(part) + 1];
  }
  /// Finishes a grain whose pair load f = (force, torque) is summed: sidewalls, closing
  /// half kick, stored force and torque.
  struct GrainEnd;
  void wall_force(std::size_t i, double f[6]);

  Particles p_;
  EngineParams params_;
  NeighbourList nl_;
  WallHistory wall_;
  double zeta_ = 0;
  bool wide_ = false;  // the four-lane contact law runs
  double kt_ = 0;
  double time_ = 0;
  std::uint64_t step_ = 0;
  bool rebuild_due_ = false;  // the list is stale (another skin): rebuild at the next step
  std::size_t contacts_ = 0;
  struct alignas(64) ThreadWorst { double disp2 = 0; };
  std::vector<ThreadWorst> worst_;  // per thread: largest squared displacement this step
  struct alignas(64) ThreadSpread { NeighbourList::Spread s; };
  std::vector<ThreadSpread> spread_;  // per thread: range of its grains' displacements
  std::vector<PosRad> pos_;
  std::vector<Motion> motion_;
  std::vector<std::vector<Load>> loads_;  // one per partition
  std::vector<std::size_t> part_contacts_;
  // per thread (kick and drift) or partition (finishing): groups of four the four-lane code left
  std::vector<std::vector<std::uint32_t>> skipped_;
};

}  // namespace chute
