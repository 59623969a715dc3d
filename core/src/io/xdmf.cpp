// XDMF sidecars for checkpoints and trajectories (chute/io/xdmf.hpp).
#include "chute/io/xdmf.hpp"

#include <hdf5.h>

#include <cstdio>
#include <string>

#include "chute/analysis/svg_chart.hpp"
#include "chute/io/atomic_file.hpp"
#include "chute/io/trajectory.hpp"

namespace chute {

namespace fs = std::filesystem;

namespace {

// an HDF5 identifier closed when it goes out of scope
struct H5Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~H5Handle() {
    if (id >= 0) close(id);
  }
};

std::string dims_text(const std::vector<std::uint64_t>& d) {
  std::string s;
  for (std::uint64_t v : d) s += (s.empty() ? "" : " ") + std::to_string(v);
  return s;
}


std::string data_item(const std::string& file, const XdmfArray& a, const char* number, int precision) {
  return "<DataItem Dimensions=\"" + dims_text(a.dims) + "\" NumberType=\"" + number + "\" Precision=\"" +
         std::to_string(precision) + "\" Format=\"HDF\">" + svg::xml_escape(file) + ":" + a.path + "</DataItem>";
}

void grid(std::string& out, const XdmfSource& s, const XdmfFrame& f, const std::string& indent) {
  char time[64];
  std::snprintf(time, sizeof time, "%.17g", f.time);
  const std::string in = indent + "  ";
  out += indent + "<Grid Name=\"grains_step_" + std::to_string(f.step) + "\" GridType=\"Uniform\">\n";
  out += in + "<Time Value=\"" + time + "\"/>\n";
  out += in + "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(s.n) +
         "\" NodesPerElement=\"1\"/>\n";
  out += in + "<Geometry GeometryType=\"XYZ\">" + data_item(s.h5_file, f.position, "Float", 8) + "</Geometry>\n";
  auto attribute = [&](const char* name, const char* type, const XdmfArray& a, const char* number, int precision) {
    out += in + "<Attribute Name=\"" + name + "\" AttributeType=\"" + type + "\" Center=\"Node\">" +
           data_item(s.h5_file, a, number, precision) + "</Attribute>\n";
  };
  attribute("radius", "Scalar", s.radius, "Float", 8);
  attribute("velocity", "Vector", f.velocity, "Float", 8);
  attribute("angular_velocity", "Vector", f.angular_velocity, "Float", 8);
  attribute("id", "Scalar", s.id, "Int", 8);
  out += indent + "</Grid>\n";
}

// the shape of a dataset, or empty when there is none
std::vector<std::uint64_t> shape_of(hid_t file, const std::string& path) {
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) <= 0) return {};
  H5Handle ds{H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose};
  if (ds.id < 0) return {};
  H5Handle space{H5Dget_space(ds.id), H5Sclose};
  const int rank = H5Sget_simple_extent_ndims(space.id);
  if (rank <= 0) return {};
  std::vector<hsize_t> d(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.id, d.data(), nullptr);
  return {d.begin(), d.end()};
}

// the product of the dimensions, and whether the last one is `last` (0: any)
std::uint64_t count_of(const std::vector<std::uint64_t>& d) {
  std::uint64_t c = d.empty() ? 0 : 1;
  for (std::uint64_t v : d) c *= v;
  return c;
}

template <class T>
std::vector<T> read_all(hid_t file, const std::string& path, hid_t type, std::size_t n) {
  std::vector<T> v(n);
  H5Handle ds{H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose};
  if (ds.id < 0 || (n > 0 && H5Dread(ds.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)) return {};
  return v;
}

}  // namespace

XdmfSource trajectory_source(const std::string& h5_file, std::uint64_t n, const std::vector<std::uint64_t>& steps,
                             const std::vector<double>& times) {
  XdmfSource s;
  s.h5_file = h5_file;
  s.n = n;
  s.radius = {"/particles/grains/radius", {n}};
  s.id = {"/particles/grains/id", {n}};
  s.frames.resize(steps.size());
  const char* elements[3] = {"position", "velocity", "angular_velocity"};
  for (std::size_t k = 0; k < steps.size(); ++k) {
    XdmfFrame& f = s.frames[k];
    f.step = steps[k];
    f.time = times[k];
    f.position = {trajectory_frame_path(k, elements[0]), {n, 3}};
    f.velocity = {trajectory_frame_path(k, elements[1]), {n, 3}};
    f.angular_velocity = {trajectory_frame_path(k, elements[2]), {n, 3}};
  }
  return s;
}

std::string xdmf_document(const XdmfSource& s) {
  std::string out = "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n  <Domain>\n";
  if (s.frames.size() == 1) {
    grid(out, s, s.frames[0], "    ");
  } else {
    out += "    <Grid Name=\"grains\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const XdmfFrame& f : s.frames) grid(out, s, f, "      ");
    out += "    </Grid>\n";
  }
  out += "  </Domain>\n</Xdmf>\n";
  return out;
}

XdmfSource describe_grains_file(const fs::path& h5) {
  H5E_auto2_t func = nullptr;
  void* data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &func, &data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  struct Restore {
    H5E_auto2_t f;
    void* d;
    ~Restore() { H5Eset_auto2(H5E_DEFAULT, f, d); }
  } restore{func, data};

  const std::string name = h5.string();
  if (H5Fis_hdf5(name.c_str()) <= 0) throw XdmfError(name + ": not an HDF5 file");
  H5Handle file{H5Fopen(name.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  if (file.id < 0) throw XdmfError(name + ": HDF5 cannot open it");
  auto fail = [&](const std::string& why) -> XdmfError { return XdmfError(name + ": " + why); };

  XdmfSource s;
  s.h5_file = h5.filename().string();
  const std::string g = "/particles/grains/";
  const bool trajectory = H5Aexists(file.id, kTrajectoryAttr) > 0;
  const std::string radius = trajectory ? g + "radius" : g + "radius/value";
  const std::string id = trajectory ? g + "id" : g + "id/value";
  s.radius = {radius, shape_of(file.id, radius)};
  s.id = {id, shape_of(file.id, id)};
  if (s.radius.dims.empty()) throw fail("no dataset " + radius + " (neither a checkpoint nor a trajectory)");
  s.n = count_of(s.radius.dims);
  if (count_of(s.id.dims) != s.n) throw fail("dataset " + id + " missing or not of " + std::to_string(s.n) + " grains");

  auto vectors = [&](const std::string& path) {
    XdmfArray a{path, shape_of(file.id, path)};
    if (a.dims.empty() || a.dims.back() != 3 || count_of(a.dims) != 3 * s.n) {
      throw fail("dataset " + path + " missing or not " + std::to_string(s.n) + " x 3");
    }
    return a;
  };
  const char* elements[3] = {"position", "velocity", "angular_velocity"};
  if (!trajectory) {
    XdmfFrame f;
    const auto step = read_all<std::int64_t>(file.id, g + "position/step", H5T_NATIVE_INT64, 1);
    const auto time = read_all<double>(file.id, g + "position/time", H5T_NATIVE_DOUBLE, 1);
    if (step.size() != 1 || time.size() != 1) throw fail("no readable " + g + "position/step and time");
    f.step = static_cast<std::uint64_t>(step[0]);
    f.time = time[0];
    f.position = vectors(g + elements[0] + "/value");
    f.velocity = vectors(g + elements[1] + "/value");
    f.angular_velocity = vectors(g + elements[2] + "/value");
    s.frames.push_back(f);
    return s;
  }
  const auto sdims = shape_of(file.id, g + "position/step");
  const std::size_t frames = sdims.size() == 1 ? static_cast<std::size_t>(sdims[0]) : 0;
  const auto step = read_all<std::int64_t>(file.id, g + "position/step", H5T_NATIVE_INT64, frames);
  const auto time = read_all<double>(file.id, g + "position/time", H5T_NATIVE_DOUBLE, frames);
  if (step.size() != frames || time.size() != frames) throw fail("no readable " + g + "position/step and time");
  if (frames == 0) throw fail("a trajectory without frames");
  std::vector<std::uint64_t> steps(step.begin(), step.end());
  XdmfSource t = trajectory_source(s.h5_file, s.n, steps, time);
  for (const XdmfFrame& f : t.frames) {
    vectors(f.position.path);
    vectors(f.velocity.path);
    vectors(f.angular_velocity.path);
  }
  return t;
}

fs::path sidecar_path(const fs::path& h5) {
  fs::path p = h5;
  p.replace_extension(".xmf");
  return p;
}

std::size_t write_xdmf_sidecar(const fs::path& h5, const fs::path& xmf) {
  XdmfSource s = describe_grains_file(h5);
  std::error_code ec;
  const fs::path dir = xmf.parent_path().empty() ? fs::path(".") : xmf.parent_path();
  const fs::path rel = fs::relative(fs::absolute(h5), fs::absolute(dir), ec);
  s.h5_file = ec || rel.empty() ? fs::absolute(h5).string() : rel.string();
  write_file_atomically(xmf, xdmf_document(s));
  return s.frames.size();
}

}  // namespace chute
