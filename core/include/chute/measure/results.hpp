#pragma once
// The measurement part of a result document, and its CSV and SVG exports.
//
// profiles_json returns one JSON object (as text) with the keys
//   profiles    vertical profiles on the slab grid, in the simulation frame (z) and as the
//               paper's depth (zeta = z0 - z), with block uncertainties and fit curves;
//   transverse  (y, z) profiles as 2-D arrays [slab][cell] with their axes, and the
//               depth-band transverse v_x with its cosh fit;
//   scalars     every fitted or measured number: value, uncertainty, unit (or null and why);
//   provisional true unless the sampling period ran to its end;
//   samples     number of samples averaged.
// A run that never sampled gets profiles and transverse null and every scalar null with the
// reason. docs/results.md lists every field with its unit and definition.
#include <stdexcept>
#include <string>
#include <vector>

#include "chute/measure/profiles.hpp"
#include "chute/spec/spec.hpp"

namespace chute::measure {

/// The measurement JSON of a sampler (see above). provisional is forced true while the
/// sampler has not finished.
std::string profiles_json(const ProfileSampler& sampler, const Spec& spec, bool provisional);

/// A result document that cannot be exported (not JSON, no profiles, unwritable directory).
class ResultsError : public std::runtime_error {
 public:
  enum class Kind { document, io };  ///< bad or profile-less document; file-system failure
  ResultsError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// Writes profiles.csv (one row per slab), transverse.csv (one row per (y, z) cell) and
/// scalars.csv (one row per scalar) into dir, creating it if needed, from the text of a result
/// document holding profiles_json's keys. Empty cells are missing values. Returns the paths
/// written; throws ResultsError.
std::vector<std::string> write_profiles_csv(const std::string& result_json_text, const std::string& dir);

/// Writes profiles.svg (nu, v_x, T and log10 v_x against depth, with the fits) and
/// transverse.svg (the depth-band v_x across the gap with its cosh fit) into dir.
/// Returns the paths written; throws ResultsError.
std::vector<std::string> write_profile_plots(const std::string& result_json_text, const std::string& dir);

}  // namespace chute::measure
