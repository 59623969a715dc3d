#include "chute/engine/neighbours.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

#include "neighbour_scan.hpp"
#include "pair_lanes.hpp"

namespace chute {

namespace {

int cells_along(double extent, double min_size) {
  return std::max(1, static_cast<int>(std::floor(extent / min_size)));
}

int clamp_index(double coord, double lo, double size, int count) {
  const int c = static_cast<int>(std::floor((coord - lo) / size));
  return std::clamp(c, 0, count - 1);
}

}  // namespace

// Slots [k, end) hold grains of up to three neighbouring cells of one row of the grid.
// Every slot is written, and kept (counted) only if it passes.
void NeighbourList::scan_slots(const Box& box, std::uint32_t k, std::uint32_t end, double xi, double yi,
                               double zi, double ri, std::uint32_t lowest, Found& out) const {
  std::size_t m = out.used;
  if (out.slot.size() < m + (end - k) + 4) out.slot.resize(2 * (m + (end - k) + 4));  // only while it grows
  std::uint32_t* o = out.slot.data() + m;
#if CHUTE_PAIR_LANES_AVX2
  if (wide_scan_) {
    const detail::ScanQuery q{xi, yi, zi, ri, cut_extra_, box.lx, box.periodic_x, lowest};
    out.used = m + detail::scan_slots_avx2(&slots_[0].x, cell_items_.data(), k, end, q, o);
    return;
  }
#endif
  std::size_t kept = 0;
  for (; k < end; ++k) {
    const Slot& s = slots_[k];
    const std::uint32_t j = cell_items_[k];
    const double ddx = box.wrap_dx(xi - s.x);
    const double ddy = yi - s.y;
    const double ddz = zi - s.z;
    const double cut = ri + s.r + cut_extra_;
    const bool keep = (j >= lowest) & (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut);
    o[kept] = j;
    kept += keep;
  }
  out.used = m + kept;
}

std::uint32_t NeighbourList::collect_partners(const Particles& p, const Box& box, std::size_t i,
                                              Found& out) const {
  const std::uint32_t c = cell_of_[i];
  const int cx = static_cast<int>(c % static_cast<std::uint32_t>(ncx_));
  const int cy = static_cast<int>(c / static_cast<std::uint32_t>(ncx_) % static_cast<std::uint32_t>(ncy_));
  const int cz = static_cast<int>(c / static_cast<std::uint32_t>(ncx_ * ncy_));
  // partners have a larger index; a frozen grain has no frozen partners
  const std::uint32_t lowest = static_cast<std::uint32_t>(
      i < p.n_frozen ? std::max<std::size_t>(i + 1, p.n_frozen) : i + 1);
  const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i];
  const std::size_t before = out.used;
  for (int dz = -1; dz <= 1; ++dz) {
    const int z = cz + dz;
    if (z < 0 || z >= ncz_) continue;
    for (int dy = -1; dy <= 1; ++dy) {
      const int y = cy + dy;
      if (y < 0 || y >= ncy_) continue;
      const std::size_t row = (static_cast<std::size_t>(z) * ncy_ + y) * ncx_;
      auto scan_cells = [&](int first, int last) {  // cells first..last of this row, inclusive
        scan_slots(box, cell_start_[row + first], cell_start_[row + last + 1], xi, yi, zi, ri, lowest, out);
      };
      if (ncx_ == 1) {
        scan_cells(0, 0);  // one column holds every image
      } else if (!box.periodic_x) {
        scan_cells(std::max(cx - 1, 0), std::min(cx + 1, ncx_ - 1));
      } else if (cx == 0) {  // periodic: the row wraps around (ncx_ >= 3 here)
        scan_cells(0, 1);
        scan_cells(ncx_ - 1, ncx_ - 1);
      } else if (cx == ncx_ - 1) {
        scan_cells(0, 0);
        scan_cells(cx - 1, cx);
      } else {
        scan_cells(cx - 1, cx + 1);
      }
    }
  }
  return static_cast<std::uint32_t>(out.used - before);
}

void NeighbourList::build(const Particles& p, const Box& box, double skin_length,
                          int partitions) {
#pragma omp parallel num_threads(partitions) if (partitions > 1)
  build_in_team(p, box, skin_length, partitions);
}

// One pass over the candidates: each thread collects the partners of the chunks of rows it
// takes into its own buffer; once the counts are summed into offsets, the chunks are copied
// into place, sorted, with the springs carried over. Which thread took which chunk does not
// show in the list: it depends neither on the team's size nor on the scheduling.
void NeighbourList::build_in_team(const Particles& p, const Box& box, double skin_length,
                                  int partitions) {
  const int team = omp_get_num_threads();
  const int tid = omp_get_thread_num();
#pragma omp single
  sort_into_cells(p, box, skin_length, team);

  // rows in chunks handed out as threads come free (a pile under a dilute layer is far from
  // even work per row); each chunk's partners go to its thread's buffer, whose place it notes
  const std::size_t n = p.n;
  const std::size_t chunks = (n + kChunkRows - 1) / kChunkRows;
  Found& found = found_[static_cast<std::size_t>(tid)];
  found.used = 0;
#pragma omp for schedule(dynamic, 1)
  for (std::size_t c = 0; c < chunks; ++c) {
    chunk_thread_[c] = static_cast<std::uint32_t>(tid);
    chunk_from_[c] = found.used;
    const std::size_t end = std::min(n, (c + 1) * kChunkRows);
    for (std::size_t i = c * kChunkRows; i < end; ++i) new_offset_[i + 1] = collect_partners(p, box, i, found);
  }  // the loop's barrier
#pragma omp single
  size_new_list();
  const bool have_old = offset.size() == n + 1;
#pragma omp for schedule(dynamic, 1)
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::uint32_t* in = found_[chunk_thread_[c]].slot.data() + chunk_from_[c];
    const std::size_t end = std::min(n, (c + 1) * kChunkRows);
    for (std::size_t i = c * kChunkRows; i < end; ++i) {
      const std::size_t m = new_offset_[i + 1] - new_offset_[i];
      std::uint32_t* out = new_partner_.data() + new_offset_[i];
      std::copy_n(in, m, out);
      in += m;
      // rows are short: insertion sort
      for (std::size_t a = 1; a < m; ++a) {
        const std::uint32_t v = out[a];
        std::size_t b = a;
        for (; b > 0 && out[b - 1] > v; --b) out[b] = out[b - 1];
        out[b] = v;
      }
      std::size_t k_old = have_old ? offset[i] : 0;
      const std::size_t k_old_end = have_old ? offset[i + 1] : 0;
      std::uint32_t springs = 0;
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t slot = new_offset_[i] + k;
        while (k_old < k_old_end && partner[k_old] < out[k]) ++k_old;
        if (k_old < k_old_end && partner[k_old] == out[k]) {
          new_xi_x_[slot] = xi_x[k_old];
          new_xi_y_[slot] = xi_y[k_old];
          new_xi_z_[slot] = xi_z[k_old];
          springs += (xi_x[k_old] != 0.0) | (xi_y[k_old] != 0.0) | (xi_z[k_old] != 0.0);
        } else {
          new_xi_x_[slot] = new_xi_y_[slot] = new_xi_z_[slot] = 0.0;
        }
      }
      row_springs_[i] = springs;
    }
  }  // the loop's barrier
#pragma omp barrier
#pragma omp single
  finish_build(p, partitions);
}

void NeighbourList::sort_into_cells(const Particles& p, const Box& box, double skin_length, int team) {
  const std::size_t n = p.n;
  skin = skin_length;
  cut_extra_ = skin_length;
  double rmax = 0;
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {std::numeric_limits<double>::lowest(), std::numeric_limits<double>::lowest(),
                  std::numeric_limits<double>::lowest()};
  for (std::size_t i = 0; i < n; ++i) {
    rmax = std::max(rmax, p.radius[i]);
    lo[0] = std::min(lo[0], p.x[i]); hi[0] = std::max(hi[0], p.x[i]);
    lo[1] = std::min(lo[1], p.y[i]); hi[1] = std::max(hi[1], p.y[i]);
    lo[2] = std::min(lo[2], p.z[i]); hi[2] = std::max(hi[2], p.z[i]);
  }
  if (n == 0) { lo[0] = lo[1] = lo[2] = 0; hi[0] = hi[1] = hi[2] = 1; }
  const double cs = 2.0 * rmax + skin_length;

  // grid: periodic x spans [0, lx); other directions span the grains
  if (box.periodic_x) {
    lox_ = 0; ncx_ = cells_along(box.lx, cs);
    if (ncx_ < 3) ncx_ = 1;  // fewer than three columns would visit a cell twice
    csx_ = box.lx / ncx_;
  } else {
    lox_ = lo[0]; ncx_ = cells_along(hi[0] - lo[0], cs); csx_ = std::max(cs, (hi[0] - lo[0]) / ncx_);
  }
  loy_ = lo[1]; ncy_ = cells_along(hi[1] - lo[1], cs); csy_ = std::max(cs, (hi[1] - lo[1]) / ncy_);
  loz_ = lo[2]; ncz_ = cells_along(hi[2] - lo[2], cs); csz_ = std::max(cs, (hi[2] - lo[2]) / ncz_);
  // grains thrown far away must not make the grid huge: coarsen z, then y
  const std::size_t max_cells = 8 * n + 4096;
  while (static_cast<std::size_t>(ncx_) * ncy_ * ncz_ > max_cells && ncz_ > 1) {
    ncz_ = (ncz_ + 1) / 2; csz_ = std::max(cs, (hi[2] - lo[2]) / ncz_);
  }
  while (static_cast<std::size_t>(ncx_) * ncy_ * ncz_ > max_cells && ncy_ > 1) {
    ncy_ = (ncy_ + 1) / 2; csy_ = std::max(cs, (hi[1] - lo[1]) / ncy_);
  }
  const std::size_t cells = static_cast<std::size_t>(ncx_) * ncy_ * ncz_;
  // grow scratch with slack so that rebuilds in a running simulation stop allocating
  if (cell_start_.capacity() < cells + 1) cell_start_.reserve(cells + cells / 4 + 64);
  if (count_.capacity() < cells) count_.reserve(cells + cells / 4 + 64);

  // counting sort of the grains by cell (stable: ascending index within a cell)
  cell_of_.resize(n);
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = clamp_index(p.x[i], lox_, csx_, ncx_);
    const int cy = clamp_index(p.y[i], loy_, csy_, ncy_);
    const int cz = clamp_index(p.z[i], loz_, csz_, ncz_);
    const std::uint32_t c = static_cast<std::uint32_t>((static_cast<std::size_t>(cz) * ncy_ + cy) * ncx_ + cx);
    cell_of_[i] = c;
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(n);
  count_.assign(cells, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = cell_of_[i];
    cell_items_[cell_start_[c] + count_[c]++] = static_cast<std::uint32_t>(i);
  }

  // three more entries: the four-lane search reads a whole group past the end of a run
  cell_items_.resize(n + 3, 0);
  slots_.resize(n + 3, Slot{0, 0, 0, 0});
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = cell_items_[k];
    slots_[k] = Slot{p.x[i], p.y[i], p.z[i], p.radius[i]};
  }
  if (found_.size() < static_cast<std::size_t>(team)) found_.resize(static_cast<std::size_t>(team));
  for (auto& f : found_) {
    // about 7 partners per grain in a dense packing, and each scan writes a cell row ahead;
    // any thread may take any share of the rows
    const std::size_t want = 8 * n + 256;
    if (f.slot.size() < want) f.slot.resize(want + want / 4);
  }
  const std::size_t chunks = (n + kChunkRows - 1) / kChunkRows;
  chunk_thread_.resize(chunks);
  row_springs_.resize(n);
  chunk_from_.resize(chunks);

  new_offset_.resize(n + 1);
  new_offset_[0] = 0;
}

void NeighbourList::size_new_list() {
  const std::size_t n = new_offset_.size() - 1;
  for (std::size_t i = 0; i < n; ++i) new_offset_[i + 1] += new_offset_[i];
  const std::size_t total = new_offset_[n];
  if (new_partner_.capacity() < total) {
    // a dense packing has about 7 partners per grain within the cut-off
    const std::size_t want = std::max(total + total / 4 + 64, 8 * n + 64);
    new_partner_.reserve(want);
    new_xi_x_.reserve(want);
    new_xi_y_.reserve(want);
    new_xi_z_.reserve(want);
  }
  new_partner_.resize(total);
  new_xi_x_.resize(total);
  new_xi_y_.resize(total);
  new_xi_z_.resize(total);
}

void NeighbourList::finish_build(const Particles& p, int partitions) {
  const std::size_t n = p.n;
  const std::size_t total = new_offset_[n];
  offset.swap(new_offset_);
  partner.swap(new_partner_);
  xi_x.swap(new_xi_x_);
  xi_y.swap(new_xi_y_);
  xi_z.swap(new_xi_z_);

  ref_x.assign(p.x.begin(), p.x.end());
  ref_y.assign(p.y.begin(), p.y.end());
  ref_z.assign(p.z.begin(), p.z.end());

  // partitions of about equal work: one unit per grain and per pair slot, and
  // kContactWork more per pair in contact (one that carries a spring: the contact law runs
  // only for those, and a pile under a dilute layer holds most of them); each starts on a
  // multiple of four grains, so that its four-grain groups never straddle a cache line of
  // the particle arrays
  part_begin.resize(static_cast<std::size_t>(partitions) + 1);
  auto row_work = [&](std::size_t r) {
    return 1.0 + (offset[r + 1] - offset[r]) + kContactWork * row_springs_[r];
  };
  double work = 0;
  for (std::size_t r = 0; r < n; ++r) work += row_work(r);
  std::size_t i = 0;
  double before = 0;  // the work of rows [0, i)
  part_begin[0] = 0;
  for (int t = 1; t < partitions; ++t) {
    const double target = work * t / partitions;
    for (; i < n && before < target; ++i) before += row_work(i);
    part_begin[t] = std::max(part_begin[t - 1], std::min(n, (i + 2) / 4 * 4));
  }
  part_begin[partitions] = n;
  index_partitions();
  ++builds;
}

// A grain whose loads all come from rows of its own partition can be finished as soon as
// its own row is summed; the others (listed by a row of an earlier partition) wait until
// every partition is done.
void NeighbourList::index_partitions() {
  const std::size_t n = offset.empty() ? 0 : offset.size() - 1;
  const std::size_t parts = part_begin.size() - 1;
  shared.assign(n, 0);
  for (std::size_t t = 0; t + 1 < parts; ++t) {
    const std::size_t next = part_begin[t + 1];
    for (std::size_t i = part_begin[t]; i < next; ++i) {
      for (std::uint32_t k = offset[i]; k < offset[i + 1]; ++k) {
        if (partner[k] >= next) shared[partner[k]] = 1;
      }
    }
  }
  if (shared_rows.capacity() < n) shared_rows.reserve(n);
  shared_rows.clear();
  shared_begin.assign(parts + 1, 0);
  for (std::size_t t = 0; t < parts; ++t) {
    for (std::size_t i = part_begin[t]; i < part_begin[t + 1]; ++i) {
      if (shared[i]) shared_rows.push_back(static_cast<std::uint32_t>(i));
    }
    shared_begin[t + 1] = shared_rows.size();
  }
}

void NeighbourList::set_wide_search(bool on) {
#if CHUTE_PAIR_LANES_AVX2
  wide_scan_ = on && detail::have_avx2();
#else
  wide_scan_ = false;
  (void)on;
#endif
}

double NeighbourList::max_displacement2(const Particles& p, const Box& box) const {
  const double none[3] = {0, 0, 0};
  return max_shifted_displacement2(p, box, 0, p.n, none);
}

void NeighbourList::Spread::join(const Spread& o) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(lo[a], o.lo[a]);
    hi[a] = std::max(hi[a], o.hi[a]);
  }
}

void NeighbourList::Spread::join_zero() {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(lo[a], 0.0);
    hi[a] = std::max(hi[a], 0.0);
  }
}

void NeighbourList::spread_of(const Particles& p, const Box& box, std::size_t begin, std::size_t end,
                              Spread& s) const {
  double lx = s.lo[0], hx = s.hi[0], ly = s.lo[1], hy = s.hi[1], lz = s.lo[2], hz = s.hi[2];
  for (std::size_t i = std::max(begin, p.n_frozen); i < end; ++i) {
    const double dx = box.wrap_dx(p.x[i] - ref_x[i]);
    const double dy = p.y[i] - ref_y[i];
    const double dz = p.z[i] - ref_z[i];
    lx = std::min(lx, dx); hx = std::max(hx, dx);
    ly = std::min(ly, dy); hy = std::max(hy, dy);
    lz = std::min(lz, dz); hz = std::max(hz, dz);
  }
  s.lo[0] = lx; s.hi[0] = hx; s.lo[1] = ly; s.hi[1] = hy; s.lo[2] = lz; s.hi[2] = hz;
}

double NeighbourList::max_shifted_displacement2(const Particles& p, const Box& box, std::size_t begin,
                                                std::size_t end, const double shift[3]) const {
  double worst = 0;
  for (std::size_t i = std::max(begin, p.n_frozen); i < end; ++i) {
    const double dx = box.wrap_dx(p.x[i] - ref_x[i]) - shift[0];
    const double dy = p.y[i] - ref_y[i] - shift[1];
    const double dz = p.z[i] - ref_z[i] - shift[2];
    worst = std::max(worst, dx * dx + dy * dy + dz * dz);
  }
  return worst;
}

std::size_t NeighbourList::springs_in_use() const {
  std::size_t c = 0;
  for (std::size_t k = 0; k < partner.size(); ++k) {
    if (xi_x[k] != 0.0 || xi_y[k] != 0.0 || xi_z[k] != 0.0) ++c;
  }
  return c;
}

}  // namespace chute
