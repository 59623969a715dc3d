#pragma once
// XDMF sidecars: a small XML file next to an HDF5 file of grains (a checkpoint or a
// trajectory) that tells ParaView (and VisIt) how to read it as particles: Polyvertex
// topology over the grains, XYZ geometry from the positions, and velocity, angular
// velocity, radius and id as node attributes. Every array is referenced as a whole HDF5
// dataset, never through a HyperSlab (ParaView 5.11's Xdmf3 reader crashes on those), so
// both of ParaView's XDMF readers open the file. docs/snapshots.md says how to view it.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace chute {

/// One dataset a sidecar references: its path in the HDF5 file and its shape.
struct XdmfArray {
  std::string path;
  std::vector<std::uint64_t> dims;
};

/// One instant of the grains.
struct XdmfFrame {
  std::uint64_t step = 0;
  double time = 0;
  XdmfArray position, velocity, angular_velocity;  ///< N x 3 values each (any leading 1s)
};

/// What a sidecar describes: the grains of one HDF5 file.
struct XdmfSource {
  std::string h5_file;         ///< the HDF5 file as the sidecar names it (relative to the sidecar)
  std::uint64_t n = 0;         ///< grains
  XdmfArray radius, id;        ///< N values each (constant over frames)
  std::vector<XdmfFrame> frames;
};

class XdmfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The sidecar's XML: one uniform grid for a single frame, a temporal collection of grids
/// for several.
std::string xdmf_document(const XdmfSource& source);

/// Reads the layout of an HDF5 file of grains: a checkpoint (one frame, the H5MD arrays
/// /particles/grains/<element>/value of shape (1, N, 3)) or a trajectory
/// (chute/io/trajectory.hpp: one flat N x 3 dataset per frame and element). Throws
/// XdmfError naming the file and the dataset when neither layout is found.
XdmfSource describe_grains_file(const std::filesystem::path& h5);

/// The source of a trajectory file named `h5_file` (as the sidecar names it) of `n` grains
/// whose frames were taken at `steps` and `times` (chute/io/trajectory.hpp's layout).
XdmfSource trajectory_source(const std::string& h5_file, std::uint64_t n, const std::vector<std::uint64_t>& steps,
                             const std::vector<double>& times);

/// Writes the sidecar of `h5` to `xmf` atomically (the HDF5 file is named relative to the
/// sidecar's directory); returns the frames described.
std::size_t write_xdmf_sidecar(const std::filesystem::path& h5, const std::filesystem::path& xmf);

/// The sidecar name of an HDF5 file: FILE.h5 -> FILE.xmf.
std::filesystem::path sidecar_path(const std::filesystem::path& h5);

}  // namespace chute
