// The trajectory writer (chute/io/trajectory.hpp): H5MD time series appended frame by frame.
#include "chute/io/trajectory.hpp"

#include <hdf5.h>

#include <cstdio>
#include <stdexcept>
#include <system_error>
#include <type_traits>

#include "chute/io/atomic_file.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/io/xdmf.hpp"
#include "chute/simulation.hpp"

namespace chute {

namespace fs = std::filesystem;
static_assert(std::is_same_v<hid_t, std::int64_t>, "hid_t is stored as int64_t");

namespace {

constexpr int kTrajectoryLayout = 1;
constexpr const char* kElements[3] = {"position", "velocity", "angular_velocity"};
const std::string kGrains = "/particles/grains/";

struct H5Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  H5Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~H5Handle() {
    if (id >= 0) close(id);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
};

// HDF5's error printing off while it lives (failures are reported by exceptions)
struct QuietHdf5 {
  H5E_auto2_t func = nullptr;
  void* data = nullptr;
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func, data); }
};

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw std::runtime_error("trajectory " + file.string() + ": " + what);
}

void check(herr_t e, const fs::path& file, const std::string& what) {
  if (e < 0) fail(file, what);
}

hid_t check_id(hid_t id, const fs::path& file, const std::string& what) {
  if (id < 0) fail(file, what);
  return id;
}

void string_attr(hid_t obj, const char* name, const std::string& value) {
  H5Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, value.size() + 1);
  H5Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  H5Handle a{H5Acreate2(obj, name, type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  H5Awrite(a.id, type.id, value.c_str());
}

std::string read_string_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return {};
  H5Handle a{H5Aopen(obj, name, H5P_DEFAULT), H5Aclose};
  H5Handle type{H5Aget_type(a.id), H5Tclose};
  std::string s(H5Tget_size(type.id), '\0');
  if (H5Aread(a.id, type.id, s.data()) < 0) return {};
  return s.substr(0, s.find('\0'));
}

// an extendible dataset of shape (0, rest...), chunked one frame at a time
hid_t series(hid_t file, const std::string& path, hid_t type, std::vector<hsize_t> rest, hid_t lcpl) {
  std::vector<hsize_t> dims{0}, max{H5S_UNLIMITED}, chunk{1};
  for (hsize_t r : rest) {
    dims.push_back(r);
    max.push_back(r);
    chunk.push_back(r);
  }
  H5Handle space{H5Screate_simple(static_cast<int>(dims.size()), dims.data(), max.data()), H5Sclose};
  H5Handle dcpl{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
  H5Pset_chunk(dcpl.id, static_cast<int>(chunk.size()), chunk.data());
  return H5Dcreate2(file, path.c_str(), type, space.id, lcpl, dcpl.id, H5P_DEFAULT);
}

// the first dimension of a dataset
hsize_t length_of(hid_t ds) {
  H5Handle space{H5Dget_space(ds), H5Sclose};
  hsize_t d[3] = {0, 0, 0};
  if (H5Sget_simple_extent_ndims(space.id) < 1) return 0;
  H5Sget_simple_extent_dims(space.id, d, nullptr);
  return d[0];
}

// writes `data` as row `row` of an extendible dataset of shape (F, rest...)
herr_t write_row(hid_t ds, hsize_t row, hid_t type, const void* data, const std::vector<hsize_t>& rest) {
  std::vector<hsize_t> dims{row + 1}, start{row}, count{1};
  for (hsize_t r : rest) {
    dims.push_back(r);
    start.push_back(0);
    count.push_back(r);
  }
  if (H5Dset_extent(ds, dims.data()) < 0) return -1;
  H5Handle fspace{H5Dget_space(ds), H5Sclose};
  H5Sselect_hyperslab(fspace.id, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  H5Handle mspace{H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose};
  return H5Dwrite(ds, type, mspace.id, fspace.id, H5P_DEFAULT, data);
}

}  // namespace

std::string trajectory_frame_path(std::size_t k, const std::string& element) {
  return "/xdmf/" + std::to_string(k) + "/" + element;
}

TrajectoryWriter::TrajectoryWriter(Run& run, fs::path file, std::uint64_t every)
    : file_(std::move(file)), every_(every) {
  if (every_ == 0) throw std::invalid_argument("trajectory: every must be >= 1 step");
  const Particles& p = run.simulation().particles();
  n_ = p.n;
  buf_.resize(3 * n_);
  spec_hash_ = hex64(spec_hash(run.spec()));
  QuietHdf5 quiet;
  const std::uint64_t step = run.simulation().step_count();
  std::error_code ec;
  if (step > 0 && fs::exists(file_, ec)) {
    if (!reopen(run)) {
      close();
      fs::rename(file_, fs::path(file_.string() + ".rejected"), ec);
      create(run);
    }
  } else {
    if (step > 0) {
      recovery_ = file_.string() + " not found: the trajectory begins at step " + std::to_string(step);
    }
    create(run);
  }
  steps_.reserve(frames_ + 1024);
  times_.reserve(frames_ + 1024);
  run.add_observer(this);
}

TrajectoryWriter::~TrajectoryWriter() { close(); }

void TrajectoryWriter::close() {
  for (auto& v : value_) {
    if (v >= 0) H5Dclose(v);
    v = -1;
  }
  if (step_ >= 0) H5Dclose(step_);
  if (time_ >= 0) H5Dclose(time_);
  step_ = time_ = -1;
  if (file_id_ >= 0) H5Fclose(file_id_);
  file_id_ = -1;
}

void TrajectoryWriter::create(const Run& run) {
  const std::string name = file_.string();
  std::error_code ec;
  if (file_.has_parent_path()) fs::create_directories(file_.parent_path(), ec);
  file_id_ = check_id(H5Fcreate(name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), file_, "cannot create it");
  H5Handle lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  const int layout = kTrajectoryLayout;
  {
    H5Handle space{H5Screate(H5S_SCALAR), H5Sclose};
    H5Handle a{H5Acreate2(file_id_, kTrajectoryAttr, H5T_STD_I32LE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    check(H5Awrite(a.id, H5T_NATIVE_INT32, &layout), file_, "cannot write its attributes");
  }
  string_attr(file_id_, "spec_hash", spec_hash_);
  {
    H5Handle h5md{H5Gcreate2(file_id_, "/h5md", lcpl.id, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
    const std::int32_t version[2] = {1, 1};
    const hsize_t two = 2;
    H5Handle space{H5Screate_simple(1, &two, nullptr), H5Sclose};
    H5Handle a{H5Acreate2(h5md.id, "version", H5T_STD_I32LE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    H5Awrite(a.id, H5T_NATIVE_INT32, version);
    H5Handle creator{H5Gcreate2(file_id_, "/h5md/creator", lcpl.id, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
    string_attr(creator.id, "name", "chute");
    H5Handle author{H5Gcreate2(file_id_, "/h5md/author", lcpl.id, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
    string_attr(author.id, "name", "chute");
  }
  const Particles& p = run.simulation().particles();
  const hsize_t n = n_;
  H5Handle nspace{H5Screate_simple(1, &n, nullptr), H5Sclose};
  {
    H5Handle ds{H5Dcreate2(file_id_, (kGrains + "radius").c_str(), H5T_IEEE_F64LE, nspace.id, lcpl.id, H5P_DEFAULT,
                           H5P_DEFAULT),
                H5Dclose};
    check(H5Dwrite(ds.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.radius.data()), file_, "cannot write radius");
    std::vector<std::int64_t> id(n_);
    for (std::size_t i = 0; i < n_; ++i) id[i] = static_cast<std::int64_t>(i);
    H5Handle ids{H5Dcreate2(file_id_, (kGrains + "id").c_str(), H5T_STD_I64LE, nspace.id, lcpl.id, H5P_DEFAULT,
                            H5P_DEFAULT),
                 H5Dclose};
    check(H5Dwrite(ids.id, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, id.data()), file_, "cannot write id");
    const double edges[3] = {run.simulation().params().box.lx, run.spec().geometry.W, 0.0};
    const hsize_t three = 3;
    H5Handle espace{H5Screate_simple(1, &three, nullptr), H5Sclose};
    H5Handle box{H5Dcreate2(file_id_, (kGrains + "box/edges").c_str(), H5T_IEEE_F64LE, espace.id, lcpl.id,
                            H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose};
    H5Dwrite(box.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, edges);
  }
  for (int e = 0; e < 3; ++e) {
    const std::string g = kGrains + kElements[e];
    H5Handle v{series(file_id_, g + "/value", H5T_IEEE_F64LE, {n, 3}, lcpl.id), H5Dclose};
    check_id(v.id, file_, "cannot create " + g + "/value");
    if (e == 0) {
      H5Handle s{series(file_id_, g + "/step", H5T_STD_I64LE, {}, lcpl.id), H5Dclose};
      H5Handle t{series(file_id_, g + "/time", H5T_IEEE_F64LE, {}, lcpl.id), H5Dclose};
      check(s.id < 0 || t.id < 0 ? -1 : 0, file_, "cannot create " + g + "/step and time");
    } else {
      // H5MD: elements sampled together share one step and one time dataset
      check(H5Lcreate_hard(file_id_, (kGrains + "position/step").c_str(), file_id_, (g + "/step").c_str(), H5P_DEFAULT,
                           H5P_DEFAULT),
            file_, "cannot link " + g + "/step");
      check(H5Lcreate_hard(file_id_, (kGrains + "position/time").c_str(), file_id_, (g + "/time").c_str(), H5P_DEFAULT,
                           H5P_DEFAULT),
            file_, "cannot link " + g + "/time");
    }
  }
  open_datasets();
  frames_ = 0;
  last_step_ = UINT64_MAX;
  steps_.clear();
  times_.clear();
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), file_, "cannot flush");
}

void TrajectoryWriter::open_datasets() {
  for (int e = 0; e < 3; ++e) {
    const std::string path = kGrains + kElements[e] + "/value";
    value_[e] = check_id(H5Dopen2(file_id_, path.c_str(), H5P_DEFAULT), file_, "cannot open " + path);
  }
  step_ = check_id(H5Dopen2(file_id_, (kGrains + "position/step").c_str(), H5P_DEFAULT), file_, "cannot open step");
  time_ = check_id(H5Dopen2(file_id_, (kGrains + "position/time").c_str(), H5P_DEFAULT), file_, "cannot open time");
}

bool TrajectoryWriter::reopen(const Run& run) {
  const std::string name = file_.string();
  auto reject = [&](const std::string& why) {
    recovery_ = file_.string() + " " + why + "; set aside as .rejected, a new trajectory begins at step " +
                std::to_string(run.simulation().step_count());
    return false;
  };
  if (H5Fis_hdf5(name.c_str()) <= 0) return reject("is not a readable HDF5 file");
  file_id_ = H5Fopen(name.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file_id_ < 0) return reject("does not open");
  if (H5Aexists(file_id_, kTrajectoryAttr) <= 0) return reject("is not a trajectory");
  if (read_string_attr(file_id_, "spec_hash") != spec_hash_) return reject("belongs to another spec");
  try {
    open_datasets();
  } catch (const std::runtime_error&) {
    return reject("lacks its time series");
  }
  // a frame counts when its step, its time and its three rows are all there
  hsize_t f = std::min(length_of(step_), length_of(time_));
  for (hid_t v : value_) f = std::min(f, length_of(v));
  std::vector<std::int64_t> steps(length_of(step_));  // read whole: it may be longer than f
  if (!steps.empty() && H5Dread(step_, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, steps.data()) < 0) {
    return reject("has an unreadable step series");
  }
  std::vector<double> times(length_of(time_));
  if (!times.empty() && H5Dread(time_, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, times.data()) < 0) {
    return reject("has an unreadable time series");
  }
  frames_ = 0;
  last_step_ = UINT64_MAX;
  steps_.clear();
  times_.clear();
  const auto now = static_cast<std::int64_t>(run.simulation().step_count());
  for (hsize_t k = 0; k < f && steps[k] <= now; ++k) {
    if (k > 0 && steps[k] <= steps[k - 1]) return reject("has steps out of order");
    frames_ = k + 1;
    last_step_ = static_cast<std::uint64_t>(steps[k]);
    steps_.push_back(last_step_);
    times_.push_back(times[k]);
  }
  truncate_after(frames_);
  return true;
}

// keeps frames [0, frames): shrinks the series, removes the later views
void TrajectoryWriter::truncate_after(std::uint64_t frames) {
  const hsize_t f = frames;
  const hsize_t dims[3] = {f, n_, 3};
  for (hid_t v : value_) check(H5Dset_extent(v, dims), file_, "cannot truncate its frames");
  check(H5Dset_extent(step_, dims), file_, "cannot truncate its steps");
  check(H5Dset_extent(time_, dims), file_, "cannot truncate its times");
  for (std::size_t k = frames;; ++k) {
    const std::string g = "/xdmf/" + std::to_string(k);
    if (H5Lexists(file_id_, "/xdmf", H5P_DEFAULT) <= 0 || H5Lexists(file_id_, g.c_str(), H5P_DEFAULT) <= 0) break;
    H5Ldelete(file_id_, g.c_str(), H5P_DEFAULT);
  }
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), file_, "cannot flush");
  write_sidecar();
}

std::uint64_t TrajectoryWriter::next_boundary(std::uint64_t step) const { return (step / every_ + 1) * every_; }

void TrajectoryWriter::on_boundary(const Simulation& sim) {
  const std::uint64_t step = sim.step_count();
  if (!error_.empty() || step % every_ != 0 || (last_step_ != UINT64_MAX && step <= last_step_)) return;
  try {
    write_frame(sim);
  } catch (const std::exception& e) {
    error_ = e.what();
    if (on_error_) on_error_(error_);
  }
}

void TrajectoryWriter::on_end(Status, const Simulation& sim) { on_boundary(sim); }

void TrajectoryWriter::write_frame(const Simulation& sim) {
  QuietHdf5 quiet;
  const Particles& p = sim.particles();
  const GrainVector<double>* xyz[3][3] = {{&p.x, &p.y, &p.z}, {&p.vx, &p.vy, &p.vz}, {&p.wx, &p.wy, &p.wz}};
  const hsize_t k = frames_;
  const std::vector<hsize_t> rest{n_, 3};
  H5Handle lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  for (int e = 0; e < 3; ++e) {
    const auto& a = *xyz[e][0];
    const auto& b = *xyz[e][1];
    const auto& c = *xyz[e][2];
    for (std::size_t i = 0; i < n_; ++i) {
      buf_[3 * i] = a[i];
      buf_[3 * i + 1] = b[i];
      buf_[3 * i + 2] = c[i];
    }
    check(write_row(value_[e], k, H5T_NATIVE_DOUBLE, buf_.data(), rest), file_,
          std::string("cannot write frame ") + std::to_string(k) + " of " + kElements[e]);
    // frame k of the element as a flat N x 3 dataset (a view, no copy) for XDMF readers
    const hsize_t vdims[2] = {n_, 3};
    H5Handle vspace{H5Screate_simple(2, vdims, nullptr), H5Sclose};
    const hsize_t sdims[3] = {k + 1, n_, 3}, smax[3] = {H5S_UNLIMITED, n_, 3};
    H5Handle sspace{H5Screate_simple(3, sdims, smax), H5Sclose};
    const hsize_t start[3] = {k, 0, 0}, count[3] = {1, n_, 3};
    H5Sselect_hyperslab(sspace.id, H5S_SELECT_SET, start, nullptr, count, nullptr);
    H5Handle dcpl{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
    const std::string source = kGrains + kElements[e] + "/value";
    check(H5Pset_virtual(dcpl.id, vspace.id, ".", source.c_str(), sspace.id), file_, "cannot map a frame view");
    const std::string view = trajectory_frame_path(k, kElements[e]);
    H5Handle ds{H5Dcreate2(file_id_, view.c_str(), H5T_IEEE_F64LE, vspace.id, lcpl.id, dcpl.id, H5P_DEFAULT), H5Dclose};
    check_id(ds.id, file_, "cannot create " + view);
  }
  // the step and time last: a frame counts once they are there
  const auto step = static_cast<std::int64_t>(sim.step_count());
  const double time = sim.time();
  check(write_row(time_, k, H5T_NATIVE_DOUBLE, &time, {}), file_, "cannot write a frame's time");
  check(write_row(step_, k, H5T_NATIVE_INT64, &step, {}), file_, "cannot write a frame's step");
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), file_, "cannot flush");
  frames_ = k + 1;
  last_step_ = sim.step_count();
  steps_.push_back(last_step_);
  times_.push_back(time);
  write_sidecar();
}

void TrajectoryWriter::write_sidecar() {
  if (frames_ == 0) {  // no frame to show (yet): no sidecar naming views that are gone
    std::error_code ec;
    fs::remove(sidecar_path(file_), ec);
    return;
  }
  write_file_atomically(sidecar_path(file_), xdmf_document(trajectory_source(file_.filename().string(), n_, steps_, times_)));
}

}  // namespace chute
