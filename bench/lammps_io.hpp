#pragma once
// LAMMPS files for the benchmarks that run the other engine on our grains
// (chute_throughput, chute_crosscheck): data files (atom_style sphere), the
// include file of matching parameters read by the decks in bench/lammps/, and
// the frames of a `dump custom` read back.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "chute/engine/box.hpp"
#include "chute/engine/particles.hpp"
#include "chute/spec/spec.hpp"

namespace chute::bench {

/// The periodic box of a spec's chute: L_X periodic in x, sidewalls at y = +-W/2.
Box bench_box(const Spec& s);

/// Writes frozen grains as type 2 and mobile ones as type 1, with ids in store
/// order (id = index + 1), their velocities and spins. Atomic (written aside, renamed).
void write_data(const std::filesystem::path& path, const std::string& title, const Particles& p,
                const Box& box);

/// Reads a file written by write_data whose first line is `key`; nullopt if the file is
/// absent, of another key or malformed. Frozen grains come first, each group in id order.
std::optional<Particles> read_data(const std::filesystem::path& path, const std::string& key);

/// LAMMPS variables for the decks: the data file, time step, stiffnesses, damping,
/// friction, wall positions, skin and gravity at `theta` [deg]; then `more` (further lines
/// of the caller's). Atomic, like write_data.
///
/// LAMMPS damps with m_eff * gamma_n * v_n and one gamma_n per pair style, so gamma_n is
/// set for e_n exactly for two grains of diameter 1 (m_eff = 1/2) and gamma_n_wall for a
/// diameter-1 grain on a wall (m_eff = 1); other pairs get a slightly different e_n,
/// where our engine has e_n for every pair.
void write_lammps_params(const std::filesystem::path& path, const std::filesystem::path& data,
                         const Spec& s, double theta, const std::string& more = "");

/// One frame of a `dump custom ... id type x y z vx vy vz omegax omegay omegaz radius`.
struct DumpFrame {
  std::int64_t step = 0;
  Particles particles;  ///< in id order (id k at index k - 1); frozen flag from type 2
};

/// Reads the frames of `path` one at a time and hands each to `each`; returns the count.
/// Throws std::runtime_error naming the file, the frame and the reason on a malformed
/// frame (missing columns, an id out of range or repeated, a short frame).
std::int64_t read_dump(const std::filesystem::path& path, const std::function<void(const DumpFrame&)>& each);

/// The profiles and scalars of the frames in `dump` taken after `first_step`, measured by the
/// ProfileSampler of `spec` exactly as a run of it samples (contacts from each frame's
/// positions; the boundary-crossing flux is not in the frames, so q_star is not measured).
/// Returns the same JSON members as a run's result adds for its profiles ("samples" counts
/// the frames used).
/// Throws std::runtime_error when a frame does not match the spec's scene or no frame is left.
nlohmann::json measure_frames(const Spec& spec, std::int64_t first_step, const std::filesystem::path& dump);

}  // namespace chute::bench
