#pragma once
// The inner search of a neighbour build: which grains of a run of cell-ordered slots lie
// within the cut-off of one grain. Scalar in neighbours.cpp, four lanes in
// neighbour_scan_avx2.cpp (chosen at run time); both give the same partners.
#include <cstddef>
#include <cstdint>

namespace chute::detail {

/// The grain searched for, and the box it lives in.
struct ScanQuery {
  double x, y, z, r;       ///< position and radius of the grain [d]
  double cut_extra;        ///< the skin [d]
  double lx;               ///< periodic length in x [d]
  bool periodic_x;
  std::uint32_t lowest;    ///< partners have at least this index
};

/// Writes to `out` the ids[k] (k in [begin, end)) whose slot (x, y, z, r: four doubles,
/// 32-byte aligned) is within r + slot r + cut_extra of the query, in slot order, and
/// returns how many. `out` must have room for end - begin + 4 entries, and `slots` and
/// `ids` must be readable three entries past `end` (what is there is ignored).
std::size_t scan_slots_avx2(const double* slots, const std::uint32_t* ids, std::size_t begin, std::size_t end,
                            const ScanQuery& q, std::uint32_t* out);

}  // namespace chute::detail
