#pragma once
// Verlet neighbour list with a skin, built through a cell grid, with the
// grain–grain contact history (tangential springs) stored beside it.
//
// The list is a half list in CSR form: grain i's partners j > i are
// partner[offset[i] .. offset[i+1]), sorted by j. Pairs of two frozen grains are
// left out. A rebuild is a pure function of the positions and the previous list
// (whose springs are carried over pair by pair), so it is deterministic and can
// be restored exactly from a checkpoint.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "chute/engine/box.hpp"
#include "chute/engine/particles.hpp"

namespace chute {

class NeighbourList {
 public:
  std::vector<std::uint32_t> offset;   // n + 1
  std::vector<std::uint32_t> partner;  // j of each pair slot
  std::vector<double> xi_x, xi_y, xi_z;  // tangential spring of each pair slot [d]
  GrainVector<double> ref_x, ref_y, ref_z;  // positions at the last build [d]
  std::vector<std::size_t> part_begin;  // work partitions: grains [part_begin[t], part_begin[t+1])
  double skin = 0.2;
  std::uint64_t builds = 0;

  // Derived from offset, partner and part_begin by index_partitions(), which build() calls;
  // whoever sets those three by hand (restoring a checkpoint) calls it too.
  std::vector<std::uint8_t> shared;          // n: 1 where a row of an earlier partition lists the grain
  std::vector<std::uint32_t> shared_rows;    // those grains, partition by partition, ascending
  std::vector<std::size_t> shared_begin;     // partitions + 1: partition t's in [shared_begin[t], [t+1])
  void index_partitions();

  std::size_t pairs() const { return partner.size(); }

  /// Rebuilds the list for the current positions, carrying springs over, and
  /// splits the grains into `partitions` ranges of about equal work.
  void build(const Particles& p, const Box& box, double skin_length, int partitions);
  /// The same, called by every thread of an OpenMP team that is already running (the
  /// work is shared out with orphaned worksharing constructs; outside a parallel region
  /// one thread does it all). Ends with the team synchronised.
  void build_in_team(const Particles& p, const Box& box, double skin_length, int partitions);

  /// Largest squared displacement of a mobile grain since the last build.
  double max_displacement2(const Particles& p, const Box& box) const;

  /// The per-axis range [lo, hi] of the displacements since the last build (empty: lo > hi).
  struct Spread {
    double lo[3] = {kEmptyLo, kEmptyLo, kEmptyLo};
    double hi[3] = {-kEmptyLo, -kEmptyLo, -kEmptyLo};
    static constexpr double kEmptyLo = 1e300;
    bool empty() const { return lo[0] > hi[0]; }
    void join(const Spread& o);
    /// Joins the displacement (0, 0, 0), that of a base grain.
    void join_zero();
  };
  /// The range of the displacements of grains [begin, end) (mobile ones), joined into `s`.
  void spread_of(const Particles& p, const Box& box, std::size_t begin, std::size_t end, Spread& s) const;
  /// Largest squared distance of a displacement of grains [begin, end) from `shift`.
  double max_shifted_displacement2(const Particles& p, const Box& box, std::size_t begin, std::size_t end,
                                   const double shift[3]) const;

  /// Searches four candidates at a time where the CPU has AVX2 (`on`) or one at a time;
  /// the list is the same either way.
  void set_wide_search(bool on);

  /// Number of pair slots whose spring is non-zero (contacts that carry history).
  std::size_t springs_in_use() const;

 private:
  /// The serial parts of a build: (1) the grid, the grains sorted into cells and their
  /// coordinates copied in cell order; (2) the partner counts summed into offsets and the
  /// new arrays sized; (3) the new list swapped in, reference positions and partitions.
  void sort_into_cells(const Particles& p, const Box& box, double skin_length, int team);
  void size_new_list();
  void finish_build(const Particles& p, int partitions);

  /// A thread's partners found so far: slot[0, used); slot grows, and is kept, as needed.
  struct alignas(64) Found {  // one cache line each: threads write `used` at every scan
    std::vector<std::uint32_t> slot;
    std::size_t used = 0;
  };
  /// Appends grain i's partners j > i (unsorted) to `out`; returns how many.
  std::uint32_t collect_partners(const Particles& p, const Box& box, std::size_t i, Found& out) const;
  /// Appends the grains of sorted slots [k, end) within the cut-off of grain i (at xi,
  /// yi, zi, radius ri) whose index is at least `lowest`.
  void scan_slots(const Box& box, std::uint32_t k, std::uint32_t end, double xi, double yi, double zi,
                  double ri, std::uint32_t lowest, Found& out) const;

  struct alignas(32) Slot { double x, y, z, r; };  // a grain's coordinates, in cell order

  // grid and scratch, kept between builds so that rebuilding does not allocate
  int ncx_ = 0, ncy_ = 0, ncz_ = 0;
  double lox_ = 0, loy_ = 0, loz_ = 0, csx_ = 1, csy_ = 1, csz_ = 1;
  double cut_extra_ = 0;
  bool wide_scan_ = false;  // four-lane search (the CPU has AVX2, and the build allows it)
  std::vector<std::uint32_t> cell_of_, cell_start_, cell_items_, count_;
  std::vector<Slot> slots_;                         // slots_[k]: grain cell_items_[k]
  std::vector<Found> found_;                        // per thread: the partners of its rows
  static constexpr std::size_t kChunkRows = 128;    // rows handed to a thread at a time
  std::vector<std::uint32_t> chunk_thread_;         // per chunk of rows: whose buffer holds it
  std::vector<std::size_t> chunk_from_;             // and where in it the chunk begins
  std::vector<std::uint32_t> row_springs_;          // per row: pairs whose spring carried over
  static constexpr double kContactWork = 8.0;       // a contact's work, in pair slots (measured)
  std::vector<std::uint32_t> new_offset_, new_partner_;
  std::vector<double> new_xi_x_, new_xi_y_, new_xi_z_;
};

}  // namespace chute
