// One checkpoint file: writing it atomically and reading it back with every check of
// docs/checkpoint.md. HDF5's C API, default (oldest compatible) file format.
#include "chute/io/checkpoint.hpp"

#include "chute/io/atomic_file.hpp"
#include "chute/scene/chute.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <type_traits>
#include <utility>

#ifndef CHUTE_VERSION
#define CHUTE_VERSION "unknown"
#endif

namespace chute {

static_assert(std::endian::native == std::endian::little,
              "checkpoint checksums are defined over little-endian bytes");

namespace fs = std::filesystem;

std::uint64_t fnv1a64(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::uint64_t spec_hash(const Spec& spec) {
  const std::string j = spec_to_json(spec);
  return fnv1a64(j.data(), j.size());
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

const char* to_string(CheckpointCheck c) {
  switch (c) {
    case CheckpointCheck::io: return "io";
    case CheckpointCheck::truncated: return "truncated";
    case CheckpointCheck::unreadable: return "unreadable";
    case CheckpointCheck::not_a_checkpoint: return "not a checkpoint";
    case CheckpointCheck::future_schema: return "future schema";
    case CheckpointCheck::old_schema: return "old schema";
    case CheckpointCheck::spec_mismatch: return "spec mismatch";
    case CheckpointCheck::missing: return "missing";
    case CheckpointCheck::shape: return "shape";
    case CheckpointCheck::checksum: return "checksum";
    case CheckpointCheck::not_finite: return "not finite";
    case CheckpointCheck::inconsistent: return "inconsistent";
  }
  return "?";
}

CheckpointError::CheckpointError(CheckpointCheck check, const std::string& path, const std::string& detail)
    : std::runtime_error(path + ": " + to_string(check) + ": " + detail), check_(check), path_(path) {}

namespace {

// ---- HDF5 plumbing -------------------------------------------------------------------

// owns one HDF5 identifier
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      close_ = o.close_;
    }
    return *this;
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  ~Hid() { reset(); }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  /// Closes now and reports whether closing succeeded.
  bool close() {
    const herr_t e = id_ >= 0 && close_ ? close_(id_) : 0;
    id_ = -1;
    return e >= 0;
  }
  void reset() { close(); }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// turns off HDF5's automatic error printing while it lives
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// the descriptions on HDF5's error stack, innermost first
std::string hdf5_error_text() {
  std::string out;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD,
           [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
             auto* s = static_cast<std::string*>(data);
             if (e->desc && *e->desc) {
               if (!s->empty()) *s += "; ";
               *s += e->desc;
             }
             return 0;
           },
           &out);
  return out.empty() ? "no HDF5 error detail" : out;
}

// The HDF5 memory and file (little-endian) types of T.
template <class T>
struct H5Of {
  static std::pair<hid_t, hid_t> types() {
    if constexpr (std::is_same_v<T, double>) return {H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE};
    else if constexpr (std::is_same_v<T, std::int8_t>) return {H5T_NATIVE_INT8, H5T_STD_I8LE};
    else if constexpr (std::is_same_v<T, std::int32_t>) return {H5T_NATIVE_INT32, H5T_STD_I32LE};
    else if constexpr (std::is_same_v<T, std::uint32_t>) return {H5T_NATIVE_UINT32, H5T_STD_U32LE};
    else if constexpr (std::is_same_v<T, std::int64_t>) return {H5T_NATIVE_INT64, H5T_STD_I64LE};
    else {
      static_assert(std::is_same_v<T, std::uint64_t>, "no HDF5 type for T");
      return {H5T_NATIVE_UINT64, H5T_STD_U64LE};
    }
  }
  static hid_t mem() { return types().first; }
  static hid_t file() { return types().second; }
};

constexpr const char* kChecksumAttr = "fnv1a64";

std::string dims_text(const std::vector<hsize_t>& d) {
  std::string s = "[";
  for (std::size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + std::to_string(d[i]);
  return s + "]";
}

// digest: fnv1a64 over "path=checksum\n" lines in path order
std::string digest_of(const std::map<std::string, std::uint64_t>& sums) {
  std::string text;
  for (const auto& [path, sum] : sums) text += path + "=" + hex64(sum) + "\n";
  return hex64(fnv1a64(text.data(), text.size()));
}

// ---- writing -------------------------------------------------------------------------

class Writer {
 public:
  Writer(hid_t file, std::string file_path) : file_(file), path_(std::move(file_path)) {
    lcpl_ = Hid(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
    H5Pset_create_intermediate_group(lcpl_.get(), 1);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError(CheckpointCheck::io, path_, what + ": " + hdf5_error_text());
  }

  Hid group(const std::string& path) {
    Hid g(H5Gcreate2(file_, path.c_str(), lcpl_.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail("cannot create group " + path);
    return g;
  }

  template <class T>
  void dataset(const std::string& path, const T* data, std::vector<hsize_t> dims) {
    std::size_t count = 1;
    for (hsize_t d : dims) count *= d;
    if constexpr (std::is_same_v<T, double>) {
      for (std::size_t i = 0; i < count; ++i) {
        if (!std::isfinite(data[i])) {
          throw CheckpointError(CheckpointCheck::not_finite, path_,
                                "refusing to write " + path + ": element " + std::to_string(i) + " is not finite");
        }
      }
    }
    Hid space(dims.empty() ? H5Screate(H5S_SCALAR)
                           : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
              H5Sclose);
    Hid ds(H5Dcreate2(file_, path.c_str(), H5Of<T>::file(), space.get(), lcpl_.get(), H5P_DEFAULT, H5P_DEFAULT),
           H5Dclose);
    if (!ds.ok()) fail("cannot create dataset " + path);
    if (count > 0 && H5Dwrite(ds.get(), H5Of<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
      fail("cannot write dataset " + path);
    }
    checksum(ds.get(), path, fnv1a64(data, count * sizeof(T)));
  }

  template <class T>
  void scalar(const std::string& path, T value) { dataset(path, &value, {}); }

  template <class T>
  void vector(const std::string& path, const std::vector<T>& v) { dataset(path, v.data(), {v.size()}); }

  // (1, n, 3) from three arrays of n; (n, 3) without the frame axis
  template <class V>
  void frame3(const std::string& path, const V& a, const V& b, const V& c, bool with_frame = true) {
    using T = typename V::value_type;
    const std::size_t n = a.size();
    std::vector<T> buf(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      buf[3 * i] = a[i];
      buf[3 * i + 1] = b[i];
      buf[3 * i + 2] = c[i];
    }
    if (with_frame) {
      dataset(path, buf.data(), {1, n, 3});
    } else {
      dataset(path, buf.data(), {n, 3});
    }
  }

  void string(const std::string& path, const std::string& text) {
    Hid type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), std::max<std::size_t>(1, text.size()));
    H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid ds(H5Dcreate2(file_, path.c_str(), type.get(), space.get(), lcpl_.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) fail("cannot create dataset " + path);
    const std::string padded = text.empty() ? std::string(1, '\0') : text;
    if (H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, padded.data()) < 0) {
      fail("cannot write dataset " + path);
    }
    checksum(ds.get(), path, fnv1a64(text.data(), text.size()));
  }

  // attributes (metadata, not checksummed)
  void attr_ints(hid_t obj, const char* name, const std::vector<std::int32_t>& v, bool as_array) {
    const hsize_t n = v.size();
    Hid space(as_array ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_SCALAR), H5Sclose);
    Hid a(H5Acreate2(obj, name, H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), H5T_NATIVE_INT32, v.data()) < 0) fail(std::string("cannot write attribute ") + name);
  }
  void attr_strings(hid_t obj, const char* name, const std::vector<std::string>& v, bool as_array) {
    std::size_t width = 1;
    for (const auto& s : v) width = std::max(width, s.size() + 1);
    std::string buf(width * v.size(), '\0');
    for (std::size_t i = 0; i < v.size(); ++i) std::memcpy(&buf[i * width], v[i].data(), v[i].size());
    Hid type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), width);
    H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
    const hsize_t n = v.size();
    Hid space(as_array ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_SCALAR), H5Sclose);
    Hid a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), type.get(), buf.data()) < 0) fail(std::string("cannot write attribute ") + name);
  }

  const std::map<std::string, std::uint64_t>& sums() const { return sums_; }

 private:
  void checksum(hid_t ds, const std::string& path, std::uint64_t sum) {
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid a(H5Acreate2(ds, kChecksumAttr, H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), H5T_NATIVE_UINT64, &sum) < 0) fail("cannot write the checksum of " + path);
    sums_[path] = sum;
  }

  hid_t file_;
  std::string path_;
  Hid lcpl_;
  std::map<std::string, std::uint64_t> sums_;
};

std::string author_name() {
  const char* u = std::getenv("USER");
  return u && *u ? u : "chute";
}

const char* kElementPaths[] = {"id", "position", "velocity", "angular_velocity", "force", "torque",
                               "image", "radius", "mass", "inverse_mass", "inverse_inertia", "frozen"};

// the H5MD time-dependent element: step and time of the one frame, as lists of length 1
// (a scalar step would mean a sampling interval in H5MD)
void frame_clock(Writer& w, const std::string& element, std::uint64_t step, double time) {
  const std::int64_t s = static_cast<std::int64_t>(step);
  w.dataset("/particles/grains/" + element + "/step", &s, {1});
  w.dataset("/particles/grains/" + element + "/time", &time, {1});
}

bool valid_name(const std::string& s) {
  return !s.empty() && s.find('/') == std::string::npos && s != "." && s != "..";
}

// the Run's profile sampler first, then the further observers
std::vector<const ObserverState*> observer_sections(const RunState& s, const std::vector<ObserverState>& further) {
  std::vector<const ObserverState*> out{&s.sampler, &s.series, &s.steady};
  for (const ObserverState& sec : further) out.push_back(&sec);
  return out;
}

void write_contents(hid_t file, Writer& w, const RunState& s, const Spec& spec,
                    const std::vector<ObserverState>& sections) {
  const Particles& p = s.particles;
  const std::size_t n = p.n;
  const std::string g = "/particles/grains/";

  // H5MD metadata
  {
    Hid h5md = w.group("/h5md");
    w.attr_ints(h5md.get(), "version", {1, 1}, true);
    Hid author = w.group("/h5md/author");
    w.attr_strings(author.get(), "name", {author_name()}, false);
    Hid creator = w.group("/h5md/creator");
    w.attr_strings(creator.get(), "name", {"chute"}, false);
    w.attr_strings(creator.get(), "version", {CHUTE_VERSION}, false);
  }

  // grains
  for (const char* e : kElementPaths) frame_clock(w, e, s.step, s.time);
  {
    std::vector<std::int64_t> id(n);
    std::vector<std::int8_t> frozen(n);
    for (std::size_t i = 0; i < n; ++i) {
      id[i] = static_cast<std::int64_t>(i);
      frozen[i] = i < p.n_frozen ? 1 : 0;
    }
    w.dataset(g + "id/value", id.data(), {1, n});
    w.dataset(g + "frozen/value", frozen.data(), {1, n});
    const std::vector<std::int32_t> zero(n, 0);
    w.frame3(g + "image/value", p.image_x, zero, zero);
  }
  w.frame3(g + "position/value", p.x, p.y, p.z);
  w.frame3(g + "velocity/value", p.vx, p.vy, p.vz);
  w.frame3(g + "angular_velocity/value", p.wx, p.wy, p.wz);
  w.frame3(g + "force/value", p.fx, p.fy, p.fz);
  w.frame3(g + "torque/value", p.tx, p.ty, p.tz);
  w.dataset(g + "radius/value", p.radius.data(), {1, n});
  w.dataset(g + "mass/value", p.mass.data(), {1, n});
  w.dataset(g + "inverse_mass/value", p.inv_mass.data(), {1, n});
  w.dataset(g + "inverse_inertia/value", p.inv_inertia.data(), {1, n});
  {
    Hid box = w.group(g + "box");
    w.attr_ints(box.get(), "dimension", {3}, false);
    w.attr_strings(box.get(), "boundary", {"periodic", "none", "none"}, true);
    const double edges[3] = {spec.geometry.Lx, spec.geometry.W, 0.0};
    w.dataset(g + "box/edges", edges, {3});
  }

  // contact history
  {
    const ContactState& c = s.contacts;
    w.vector("/contacts/offset", c.offset);
    w.vector("/contacts/partner", c.partner);
    w.frame3("/contacts/spring", c.xi_x, c.xi_y, c.xi_z, false);
    w.frame3("/contacts/reference_position", c.ref_x, c.ref_y, c.ref_z, false);
    std::vector<std::uint64_t> parts(c.part_begin.begin(), c.part_begin.end());
    w.vector("/contacts/partition_begin", parts);
    w.scalar("/contacts/skin", c.skin);
    w.scalar<std::uint64_t>("/contacts/builds", c.builds);
    w.scalar<std::uint64_t>("/contacts/touching", s.touching);
    w.frame3("/contacts/wall/lo_spring", s.walls.lo_x, s.walls.lo_y, s.walls.lo_z, false);
    w.frame3("/contacts/wall/hi_spring", s.walls.hi_x, s.walls.hi_y, s.walls.hi_z, false);
  }

  // driver and engine scalars
  {
    w.scalar<std::uint64_t>("/state/n_grains", n);
    w.scalar<std::uint64_t>("/state/n_frozen", p.n_frozen);
    w.scalar("/state/time", s.time);
    w.scalar<std::uint64_t>("/state/step", s.step);
    w.string("/state/phase", to_string(s.phase));
    const Status st = s.status == Status::interrupted ? Status::running : s.status;
    w.string("/state/status", to_string(st));
    w.scalar<std::uint64_t>("/state/phase_start_step", s.phase_start_step);
    w.scalar<std::uint64_t>("/state/steps_run", s.steps_run);
    w.scalar("/state/wall_s", s.wall_s);
    w.vector("/state/rng_state", std::vector<std::uint64_t>(s.rng.begin(), s.rng.end()));
    w.scalar<std::int32_t>("/state/threads", s.threads);
    const double gravity[3] = {s.gravity.x, s.gravity.y, s.gravity.z};
    w.dataset("/state/gravity", gravity, {3});
    w.scalar("/state/dt", s.dt);
    w.scalar("/state/engine_dt", s.engine_dt);
    w.scalar("/state/kn", s.kn);
  }

  // observers: the Run's profile sampler, diagnostic series and steady detector, then the further ones
  w.group("/sampler");
  for (const ObserverState* sec : observer_sections(s, sections)) {
    const std::string base = "/sampler/" + sec->name + "/";
    w.group("/sampler/" + sec->name);
    for (const auto& [name, data] : sec->arrays) w.vector(base + name, data);
    for (const auto& [name, value] : sec->counters) w.scalar<std::int64_t>(base + name, value);
  }

  // spec
  {
    const std::string json = spec_to_json(spec);
    w.string("/spec/json", json);
    w.scalar<std::uint64_t>("/spec/hash", fnv1a64(json.data(), json.size()));
  }

  // file identity
  w.attr_ints(file, "chute_schema_version", {kCheckpointSchema}, false);
  w.attr_strings(file, "chute_version", {CHUTE_VERSION}, false);
  w.attr_strings(file, "digest", {digest_of(w.sums())}, false);
}


}  // namespace

CheckpointInfo write_checkpoint(const RunState& state, const Spec& spec, const fs::path& path,
                                const std::vector<ObserverState>& sections) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string where = path.string();
  for (const ObserverState* sec : observer_sections(state, sections)) {
    bool ok = valid_name(sec->name) && (sec == &state.sampler || sec->name != state.sampler.name);
    for (const auto& a : sec->arrays) ok = ok && valid_name(a.first);
    for (const auto& c : sec->counters) ok = ok && valid_name(c.first);
    if (!ok) throw CheckpointError(CheckpointCheck::io, where, "observer state '" + sec->name + "' has an invalid name");
  }
  const fs::path tmp = temporary_path(path);
  std::error_code ec;
  fs::remove(tmp, ec);
  QuietHdf5 quiet;
  std::string digest;
  try {
    // HDF5 builds the file in memory and this function writes it out: a write that fails
    // (full disk, I/O error) is then an error of ours, not a file HDF5 can never close
    // (its close would fail on the same write, leaving the file open in the library).
    std::vector<char> image;
    {
      Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
      if (!fapl.ok() || H5Pset_fapl_core(fapl.get(), std::size_t{1} << 20, false) < 0) {
        throw CheckpointError(CheckpointCheck::io, where, "cannot set up HDF5's memory driver: " + hdf5_error_text());
      }
      Hid file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
      if (!file.ok()) {
        throw CheckpointError(CheckpointCheck::io, where, "cannot create " + tmp.string() + ": " + hdf5_error_text());
      }
      Writer w(file.get(), where);
      write_contents(file.get(), w, state, spec, sections);
      digest = digest_of(w.sums());
      if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) w.fail("flush failed");
      const ssize_t size = H5Fget_file_image(file.get(), nullptr, 0);
      if (size <= 0) w.fail("cannot take the file image");
      image.resize(static_cast<std::size_t>(size));
      if (H5Fget_file_image(file.get(), image.data(), image.size()) != size) w.fail("cannot take the file image");
      if (!file.close()) throw CheckpointError(CheckpointCheck::io, where, "close failed: " + hdf5_error_text());
    }
    try {
      write_file_atomically(path, std::string_view(image.data(), image.size()));
    } catch (const std::runtime_error& e) {
      throw CheckpointError(CheckpointCheck::io, where, e.what());
    }
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  CheckpointInfo info;
  info.path = path;
  info.step = state.step;
  info.time = state.time;
  info.bytes = fs::file_size(path, ec);
  info.digest = digest;
  info.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return info;
}

CheckpointInfo write_checkpoint(const Run& run, const fs::path& path, const std::vector<ObserverState>& sections) {
  return write_checkpoint(run.export_state(), run.spec(), path, sections);
}

// ---- reading -------------------------------------------------------------------------

namespace {

class Reader {
 public:
  Reader(hid_t file, std::string file_path) : file_(file), path_(std::move(file_path)) {}

  [[noreturn]] void fail(CheckpointCheck c, const std::string& detail) const {
    throw CheckpointError(c, path_, detail);
  }

  bool exists(const std::string& path) const {
    std::size_t pos = 0;
    while ((pos = path.find('/', pos + 1)) != std::string::npos) {
      if (H5Lexists(file_, path.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
    }
    return H5Lexists(file_, path.c_str(), H5P_DEFAULT) > 0;
  }

  Hid open(const std::string& path) const {
    if (!exists(path)) fail(CheckpointCheck::missing, "no dataset " + path);
    Hid ds(H5Dopen2(file_, path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) fail(CheckpointCheck::unreadable, "cannot open " + path + ": " + hdf5_error_text());
    return ds;
  }

  std::vector<hsize_t> dims(hid_t ds) const {
    Hid space(H5Dget_space(ds), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> d(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
    return d;
  }

  std::vector<hsize_t> dims(const std::string& path) const { return dims(open(path).get()); }

  // `want`: exact dimensions; a value of kAny matches any extent
  static constexpr hsize_t kAny = ~hsize_t{0};

  template <class T>
  std::vector<T> read(const std::string& path, const std::vector<hsize_t>& want) {
    Hid ds = open(path);
    const std::vector<hsize_t> got = dims(ds.get());
    bool match = got.size() == want.size();
    for (std::size_t i = 0; match && i < got.size(); ++i) match = want[i] == kAny || want[i] == got[i];
    if (!match) fail(CheckpointCheck::shape, path + " has shape " + dims_text(got) + ", expected " + dims_text(want));
    Hid type(H5Dget_type(ds.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    const bool is_float = std::is_floating_point_v<T>;
    bool type_ok = H5Tget_size(type.get()) == sizeof(T) && cls == (is_float ? H5T_FLOAT : H5T_INTEGER);
    if (type_ok && !is_float) type_ok = (H5Tget_sign(type.get()) == H5T_SGN_2) == std::is_signed_v<T>;
    if (!type_ok) fail(CheckpointCheck::shape, path + " has the wrong element type");
    std::size_t count = 1;
    for (hsize_t d : got) count *= d;
    std::vector<T> out(count);
    if (count > 0 && H5Dread(ds.get(), H5Of<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
      fail(CheckpointCheck::unreadable, "cannot read " + path + ": " + hdf5_error_text());
    }
    verify(ds.get(), path, fnv1a64(out.data(), count * sizeof(T)));
    if constexpr (std::is_floating_point_v<T>) {
      for (std::size_t i = 0; i < count; ++i) {
        if (!std::isfinite(out[i])) fail(CheckpointCheck::not_finite, path + " element " + std::to_string(i) + " is not finite");
      }
    }
    return out;
  }

  template <class T>
  T scalar(const std::string& path) { return read<T>(path, {}).front(); }

  std::string string(const std::string& path) {
    Hid ds = open(path);
    Hid type(H5Dget_type(ds.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0 || !dims(ds.get()).empty()) {
      fail(CheckpointCheck::shape, path + " is not a fixed-length string scalar");
    }
    const std::size_t size = H5Tget_size(type.get());
    std::string text(size, '\0');
    if (H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()) < 0) {
      fail(CheckpointCheck::unreadable, "cannot read " + path + ": " + hdf5_error_text());
    }
    while (!text.empty() && text.back() == '\0') text.pop_back();
    verify(ds.get(), path, fnv1a64(text.data(), text.size()));
    return text;
  }

  // (1, n, 3) into three arrays of n
  template <class V>
  void frame3(const std::string& path, std::size_t n, V& a, V& b, V& c, bool with_frame = true) {
    using T = typename V::value_type;
    const std::vector<T> buf = with_frame ? read<T>(path, {1, n, 3}) : read<T>(path, {n, 3});
    a.resize(n);
    b.resize(n);
    c.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      a[i] = buf[3 * i];
      b[i] = buf[3 * i + 1];
      c[i] = buf[3 * i + 2];
    }
  }

  // the observers' sections under /sampler, read generically
  std::vector<ObserverState> sections() {
    std::vector<ObserverState> out;
    if (!exists("/sampler")) fail(CheckpointCheck::missing, "no group /sampler");
    for (const std::string& sec : children("/sampler")) {
      ObserverState d;
      d.name = sec;
      const std::string base = "/sampler/" + sec;
      for (const std::string& item : children(base)) {
        const std::string path = base + "/" + item;
        Hid ds = open(path);
        Hid type(H5Dget_type(ds.get()), H5Tclose);
        if (H5Tget_class(type.get()) == H5T_FLOAT) {
          d.arrays.emplace_back(item, read<double>(path, {kAny}));
        } else {
          d.counters.emplace_back(item, scalar<std::int64_t>(path));
        }
      }
      out.push_back(std::move(d));
    }
    return out;
  }

  std::vector<std::string> children(const std::string& group) const {
    Hid g(H5Gopen2(file_, group.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail(CheckpointCheck::unreadable, "cannot open group " + group);
    std::vector<std::string> names;
    H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr,
               [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
                  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
                  return 0;
                },
                &names);
    return names;
  }

  std::map<std::string, std::uint64_t>& sums() { return sums_; }

 private:
  void verify(hid_t ds, const std::string& path, std::uint64_t computed) {
    if (H5Aexists(ds, kChecksumAttr) <= 0) fail(CheckpointCheck::missing, path + " has no " + kChecksumAttr + " attribute");
    Hid a(H5Aopen(ds, kChecksumAttr, H5P_DEFAULT), H5Aclose);
    std::uint64_t stored = 0;
    if (!a.ok() || H5Aread(a.get(), H5T_NATIVE_UINT64, &stored) < 0) {
      fail(CheckpointCheck::unreadable, "cannot read the checksum of " + path);
    }
    if (stored != computed) {
      fail(CheckpointCheck::checksum, "checksum mismatch in " + path + ": stored " + hex64(stored) + ", data gives " + hex64(computed));
    }
    sums_[path] = computed;
  }

  hid_t file_;
  std::string path_;
  std::map<std::string, std::uint64_t> sums_;
};

bool read_int_attr(hid_t obj, const char* name, std::int32_t& out) {
  if (H5Aexists(obj, name) <= 0) return false;
  Hid a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  return a.ok() && H5Aread(a.get(), H5T_NATIVE_INT32, &out) >= 0;
}

bool read_string_attr(hid_t obj, const char* name, std::string& out) {
  if (H5Aexists(obj, name) <= 0) return false;
  Hid a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) return false;
  Hid type(H5Aget_type(a.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0) return false;
  std::string buf(H5Tget_size(type.get()), '\0');
  if (H5Aread(a.get(), type.get(), buf.data()) < 0) return false;
  buf.resize(std::strlen(buf.c_str()));
  out = buf;
  return true;
}

// The diagnostic series' columns: every one there, of one length, the bed's when the spec
// watches it (Reader::fail names the first that is not).
void check_series(Reader& r, const ObserverState& series, bool watch_bed) {
  std::vector<std::string> need = {"t", "ke_per_grain", "outflow_mass", "contacts_per_grain"};
  if (watch_bed) need.insert(need.end(), {"z0", "nu_creep"});
  std::size_t m = 0;
  for (const std::string& name : need) {
    const auto it = std::find_if(series.arrays.begin(), series.arrays.end(), [&](const auto& a) { return a.first == name; });
    if (it == series.arrays.end()) r.fail(CheckpointCheck::missing, "no /sampler/series/" + name);
    if (name == "t") m = it->second.size();
    if (it->second.size() != m) r.fail(CheckpointCheck::inconsistent, "/sampler/series/" + name + " differs in length from t");
  }
}

void read_contents(Reader& r, hid_t file, Checkpoint& ck, std::optional<std::uint64_t> expected) {
  using C = CheckpointCheck;
  constexpr hsize_t kAny = Reader::kAny;

  // spec: integrity, round trip, identity
  ck.spec_json = r.string("/spec/json");
  ck.spec_hash = r.scalar<std::uint64_t>("/spec/hash");
  if (fnv1a64(ck.spec_json.data(), ck.spec_json.size()) != ck.spec_hash) {
    r.fail(C::checksum, "/spec/hash does not match /spec/json");
  }
  try {
    ck.spec = parse_stored_spec(ck.spec_json);
  } catch (const SpecError& e) {
    r.fail(C::inconsistent, std::string("the stored spec is not valid here: ") + e.what());
  }
  if (spec_hash(ck.spec) != ck.spec_hash) {
    r.fail(C::inconsistent, "the stored spec does not round-trip through this program's canonical form");
  }
  if (expected && *expected != ck.spec_hash) {
    r.fail(C::spec_mismatch, "the file belongs to spec '" + ck.spec.name + "' (hash " + hex64(ck.spec_hash) +
                                 "), expected spec hash " + hex64(*expected));
  }

  // sizes, against the spec
  RunState& s = ck.state;
  const std::uint64_t n64 = r.scalar<std::uint64_t>("/state/n_grains");
  const std::uint64_t nf64 = r.scalar<std::uint64_t>("/state/n_frozen");
  const std::uint64_t base = static_cast<std::uint64_t>(base_grain_count(ck.spec));
  const std::uint64_t mobile = static_cast<std::uint64_t>(grain_count(ck.spec));
  if (nf64 != base || n64 != base + mobile) {
    r.fail(C::inconsistent, "holds " + std::to_string(n64) + " grains (" + std::to_string(nf64) +
                                " frozen), its spec gives " + std::to_string(base + mobile) + " (" + std::to_string(base) + ")");
  }
  const std::size_t n = static_cast<std::size_t>(n64);

  // grains
  Particles& p = s.particles;
  p.n = n;
  p.n_frozen = static_cast<std::size_t>(nf64);
  const std::string g = "/particles/grains/";
  s.step = r.scalar<std::uint64_t>("/state/step");
  s.time = r.scalar<double>("/state/time");
  for (const char* e : kElementPaths) {
    const std::int64_t step = r.read<std::int64_t>(g + e + "/step", {1}).front();
    const double time = r.read<double>(g + e + "/time", {1}).front();
    if (step != static_cast<std::int64_t>(s.step) || time != s.time) {
      r.fail(C::inconsistent, g + e + " is at step " + std::to_string(step) + ", /state/step says " + std::to_string(s.step));
    }
  }
  const std::vector<std::int64_t> id = r.read<std::int64_t>(g + "id/value", {1, n});
  const std::vector<std::int8_t> frozen = r.read<std::int8_t>(g + "frozen/value", {1, n});
  for (std::size_t i = 0; i < n; ++i) {
    if (id[i] != static_cast<std::int64_t>(i)) r.fail(C::inconsistent, "grain ids are not 0 .. n-1 in order");
    if ((frozen[i] != 0) != (i < p.n_frozen)) r.fail(C::inconsistent, "frozen flags disagree with /state/n_frozen");
  }
  std::vector<std::int32_t> iy, iz;
  r.frame3(g + "image/value", n, p.image_x, iy, iz);
  for (std::size_t i = 0; i < n; ++i) {
    if (iy[i] != 0 || iz[i] != 0) r.fail(C::inconsistent, "image counts in y or z, which are not periodic");
  }
  r.frame3(g + "position/value", n, p.x, p.y, p.z);
  r.frame3(g + "velocity/value", n, p.vx, p.vy, p.vz);
  r.frame3(g + "angular_velocity/value", n, p.wx, p.wy, p.wz);
  r.frame3(g + "force/value", n, p.fx, p.fy, p.fz);
  r.frame3(g + "torque/value", n, p.tx, p.ty, p.tz);
  auto read_into = [&r](GrainVector<double>& to, const std::string& path, std::size_t count) {
    const std::vector<double> v = r.read<double>(path, {1, count});
    to.assign(v.begin(), v.end());
  };
  read_into(p.radius, g + "radius/value", n);
  read_into(p.mass, g + "mass/value", n);
  read_into(p.inv_mass, g + "inverse_mass/value", n);
  read_into(p.inv_inertia, g + "inverse_inertia/value", n);
  r.read<double>(g + "box/edges", {3});

  // contacts
  s.threads = r.scalar<std::int32_t>("/state/threads");
  if (s.threads < 1 || s.threads > 256) r.fail(C::inconsistent, "thread count " + std::to_string(s.threads) + " outside [1, 256]");
  ContactState& c = s.contacts;
  c.offset = r.read<std::uint32_t>("/contacts/offset", {n + 1});
  const std::size_t pairs = r.dims("/contacts/partner").empty() ? 0 : r.dims("/contacts/partner").front();
  c.partner = r.read<std::uint32_t>("/contacts/partner", {pairs});
  if (c.offset[0] != 0 || c.offset[n] != pairs) r.fail(C::inconsistent, "/contacts/offset does not span /contacts/partner");
  for (std::size_t i = 0; i < n; ++i) {
    if (c.offset[i] > c.offset[i + 1]) r.fail(C::inconsistent, "/contacts/offset decreases at grain " + std::to_string(i));
    for (std::uint32_t k = c.offset[i]; k < c.offset[i + 1]; ++k) {
      const bool sorted = k == c.offset[i] || c.partner[k - 1] < c.partner[k];
      if (c.partner[k] <= i || c.partner[k] >= n || !sorted) {
        r.fail(C::inconsistent, "/contacts/partner of grain " + std::to_string(i) + " is not an ascending list of j > i");
      }
    }
  }
  r.frame3("/contacts/spring", pairs, c.xi_x, c.xi_y, c.xi_z, false);
  r.frame3("/contacts/reference_position", n, c.ref_x, c.ref_y, c.ref_z, false);
  const std::vector<std::uint64_t> parts =
      r.read<std::uint64_t>("/contacts/partition_begin", {static_cast<hsize_t>(s.threads) + 1});
  c.part_begin.assign(parts.begin(), parts.end());
  if (c.part_begin.front() != 0 || c.part_begin.back() != n || !std::is_sorted(c.part_begin.begin(), c.part_begin.end())) {
    r.fail(C::inconsistent, "/contacts/partition_begin does not split 0 .. n");
  }
  c.skin = r.scalar<double>("/contacts/skin");
  c.builds = r.scalar<std::uint64_t>("/contacts/builds");
  s.touching = static_cast<std::size_t>(r.scalar<std::uint64_t>("/contacts/touching"));
  r.frame3("/contacts/wall/lo_spring", n, s.walls.lo_x, s.walls.lo_y, s.walls.lo_z, false);
  r.frame3("/contacts/wall/hi_spring", n, s.walls.hi_x, s.walls.hi_y, s.walls.hi_z, false);

  // driver and engine
  const std::string phase = r.string("/state/phase");
  const std::string status = r.string("/state/status");
  const auto ph = phase_from(phase);
  const auto st = status_from(status);
  if (!ph) r.fail(C::inconsistent, "unknown phase '" + phase + "'");
  // a stopped run is stored as running (write_checkpoint)
  if (!st || *st == Status::interrupted) r.fail(C::inconsistent, "unknown status '" + status + "'");
  s.phase = *ph;
  s.status = *st;
  s.phase_start_step = r.scalar<std::uint64_t>("/state/phase_start_step");
  if (s.phase_start_step > s.step) r.fail(C::inconsistent, "the phase starts after the current step");
  s.steps_run = r.scalar<std::uint64_t>("/state/steps_run");
  s.wall_s = r.scalar<double>("/state/wall_s");
  const std::vector<std::uint64_t> rng = r.read<std::uint64_t>("/state/rng_state", {4});
  std::copy(rng.begin(), rng.end(), s.rng.begin());
  const std::vector<double> grav = r.read<double>("/state/gravity", {3});
  s.gravity = {grav[0], grav[1], grav[2]};
  s.dt = r.scalar<double>("/state/dt");
  s.engine_dt = r.scalar<double>("/state/engine_dt");
  s.kn = r.scalar<double>("/state/kn");
  if (s.dt != time_step(ck.spec)) r.fail(C::inconsistent, "/state/dt differs from the time step its spec gives on this machine");
  if (!(s.engine_dt > 0) || !(s.kn > 0)) r.fail(C::inconsistent, "engine time step and stiffness must be > 0");
  if (ck.schema == 1) {
    // schema 1 kept the series and the detector's time in /state; its transient began at the
    // phase start (the only phase that reads it)
    const std::vector<double> t = r.read<double>("/state/series/t", {kAny});
    const hsize_t m = t.size();
    s.series.name = "series";
    s.series.arrays = {{"contacts_per_grain", r.read<double>("/state/series/contacts_per_grain", {m})},
                       {"ke_per_grain", r.read<double>("/state/series/ke_per_grain", {m})},
                       {"outflow_mass", r.read<double>("/state/series/outflow_mass", {m})},
                       {"t", t}};
    // the bed's columns: there when the spec watches the bed (a spec stored before the watch
    // existed reads back with it off, and its file has none)
    if (ck.spec.protocol.watch_bed || r.exists("/state/series/z0")) {
      s.series.arrays.emplace_back("nu_creep", r.read<double>("/state/series/nu_creep", {m}));
      s.series.arrays.emplace_back("z0", r.read<double>("/state/series/z0", {m}));
      std::sort(s.series.arrays.begin(), s.series.arrays.end());
    }
    s.steady.name = "steady";
    s.steady.arrays = {{"steady_time", {r.scalar<double>("/state/steady_time")}}};
    s.steady.counters = {{"transient_start", static_cast<std::int64_t>(s.phase_start_step)}};
  }

  ck.sections = r.sections();
  const auto profiles = std::find_if(ck.sections.begin(), ck.sections.end(),
                                     [](const ObserverState& d) { return d.name == "profiles"; });
  if (profiles == ck.sections.end()) r.fail(C::missing, "no group /sampler/profiles (the profile sampler)");
  s.sampler = std::move(*profiles);
  ck.sections.erase(profiles);
  if (ck.schema >= 2) {  // the Run's own observers, from schema 2 on
    for (ObserverState* own : {&s.series, &s.steady}) {
      const std::string name = own == &s.series ? "series" : "steady";
      const auto it = std::find_if(ck.sections.begin(), ck.sections.end(),
                                   [&](const ObserverState& d) { return d.name == name; });
      if (it == ck.sections.end()) r.fail(C::missing, "no group /sampler/" + name);
      *own = std::move(*it);
      ck.sections.erase(it);
    }
  }
  check_series(r, s.series, ck.spec.protocol.watch_bed);

  // the digest over every checksum
  std::string digest;
  if (!read_string_attr(file, "digest", digest)) r.fail(C::missing, "no digest attribute on /");
  if (digest != digest_of(r.sums())) {
    r.fail(C::checksum, "the file digest " + digest + " does not match its datasets (" + digest_of(r.sums()) + ")");
  }
  ck.digest = digest;
}

}  // namespace

Checkpoint read_checkpoint(const fs::path& path, std::optional<std::uint64_t> expected_spec_hash) {
  using C = CheckpointCheck;
  const std::string where = path.string();
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw CheckpointError(C::unreadable, where, "cannot stat: " + ec.message());
  if (size == 0) throw CheckpointError(C::truncated, where, "the file is empty");
  QuietHdf5 quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0) throw CheckpointError(C::unreadable, where, "not an HDF5 file (no superblock)");
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_file_locking(fapl.get(), false, true);  // checkpoints are immutable once renamed
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
  if (!file.ok()) {
    const std::string why = hdf5_error_text();
    if (why.find("truncated") != std::string::npos) {
      throw CheckpointError(C::truncated, where, "the file is " + std::to_string(size) + " bytes, shorter than HDF5 recorded (" + why + ")");
    }
    throw CheckpointError(C::unreadable, where, "HDF5 cannot open it: " + why);
  }
  Checkpoint ck;
  std::int32_t schema = 0;
  if (!read_int_attr(file.get(), "chute_schema_version", schema)) {
    throw CheckpointError(C::not_a_checkpoint, where, "no chute_schema_version attribute on /");
  }
  if (schema > kCheckpointSchema) {
    throw CheckpointError(C::future_schema, where, "schema version " + std::to_string(schema) +
                                                       " was written by a newer chute; this one reads up to " +
                                                       std::to_string(kCheckpointSchema));
  }
  if (schema < 1) throw CheckpointError(C::old_schema, where, "schema version " + std::to_string(schema) + " is not supported");
  ck.schema = schema;
  read_string_attr(file.get(), "chute_version", ck.program_version);
  Reader r(file.get(), where);
  read_contents(r, file.get(), ck, expected_spec_hash);
  return ck;
}

std::unique_ptr<Run> Checkpoint::make_run() const {
  auto run = std::make_unique<Run>(spec);
  if (run->dt() != state.dt) {
    throw CheckpointError(CheckpointCheck::inconsistent, "", "the spec's time step differs from the checkpoint's");
  }
  try {
    run->import_state(state);
  } catch (const std::exception& e) {
    throw CheckpointError(CheckpointCheck::inconsistent, "", e.what());
  }
  return run;
}

void Checkpoint::restore(const std::string& name, Checkpointable& observer) const {
  const auto it = std::find_if(sections.begin(), sections.end(), [&](const ObserverState& d) { return d.name == name; });
  if (it == sections.end()) throw CheckpointError(CheckpointCheck::missing, "", "no /sampler/" + name + " in the checkpoint");
  try {
    load_state(*it, observer);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(CheckpointCheck::inconsistent, "", std::string("/sampler/") + name + ": " + e.what());
  }
}

}  // namespace chute
