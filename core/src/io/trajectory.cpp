// The trajectory writer (chute/io/trajectory.hpp): H5MD time series appended frame by frame.
#include "chute/io/trajectory.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <system_error>
#include <type_traits>

#include "chute/engine/simulation.hpp"
#include "chute/io/atomic_file.hpp"
#include "chute/io/checkpoint.hpp"
#include "chute/io/xdmf.hpp"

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

// ---- the journal ----------------------------------------------------------------------
//
//   header   4 words: "CHUTEFJ1", N, the spec's hash, 0
//   record   2 + 9N + 1 words: step (int64), time, position xyz of every grain, velocity
//            xyz, angular velocity xyz (float64, interleaved), fnv1a64 of the words before
//
// Little-endian words of 8 bytes, written by this machine for itself. Records are only
// appended (one write each), never rewritten: a kill can leave at worst a torn last
// record, which its checksum or its length gives away.
constexpr std::size_t kRecordHead = 2;
constexpr char kJournalMagic[9] = "CHUTEFJ1";

void write_all(int fd, const void* data, std::size_t bytes, const fs::path& file) {
  const auto* p = static_cast<const char*>(data);
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::write(fd, p + done, bytes - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("trajectory journal " + file.string() + ": " + std::strerror(n < 0 ? errno : EIO));
    done += static_cast<std::size_t>(n);
  }
}

// false at the end of the file or on a short read
bool read_all(int fd, void* data, std::size_t bytes) {
  auto* p = static_cast<char*>(data);
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::read(fd, p + done, bytes - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

struct JournalHeader {
  char magic[8];
  std::uint64_t n, spec, reserved;
};

}  // namespace

std::string trajectory_frame_path(std::size_t k, const std::string& element) {
  return "/xdmf/" + std::to_string(k) + "/" + element;
}

fs::path TrajectoryWriter::journal_path(const fs::path& file) {
  fs::path j = file;
  j += ".journal";
  return j;
}

TrajectoryWriter::TrajectoryWriter(Run& run, fs::path file, std::uint64_t every)
    : file_(std::move(file)), every_(every) {
  if (every_ == 0) throw std::invalid_argument("trajectory: every must be >= 1 step");
  const Particles& p = run.simulation().particles();
  n_ = p.n;
  rec_.resize(kRecordHead + 9 * n_ + 1);
  spec_id_ = spec_hash(run.spec());
  spec_hash_ = hex64(spec_id_);
  QuietHdf5 quiet;
  const std::uint64_t step = run.simulation().step_count();
  std::error_code ec;
  if (step > 0 && (fs::exists(file_, ec) || fs::exists(journal_path(file_), ec))) {
    recover(run);
  } else {
    if (step > 0) {
      recovery_ = file_.string() + " not found: the trajectory begins at step " + std::to_string(step);
    }
    create(run, file_);
  }
  rewrite_journal();
  steps_.reserve(frames_ + 1024);
  times_.reserve(frames_ + 1024);
  run.add_observer(this);
}

TrajectoryWriter::~TrajectoryWriter() {
  const bool clean = close() && error_.empty();
  if (journal_ >= 0) ::close(journal_);
  // the file is whole: the journal has served its purpose
  std::error_code ec;
  if (clean) fs::remove(journal_path(file_), ec);
}

bool TrajectoryWriter::close() {
  bool ok = true;
  for (auto& v : value_) {
    if (v >= 0) ok = H5Dclose(v) >= 0 && ok;
    v = -1;
  }
  if (step_ >= 0) ok = H5Dclose(step_) >= 0 && ok;
  if (time_ >= 0) ok = H5Dclose(time_) >= 0 && ok;
  step_ = time_ = -1;
  if (file_id_ >= 0) ok = H5Fclose(file_id_) >= 0 && ok;
  file_id_ = -1;
  return ok;
}

void TrajectoryWriter::create(const Run& run, const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  file_id_ = check_id(H5Fcreate(name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), path, "cannot create it");
  H5Handle lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  const int layout = kTrajectoryLayout;
  {
    H5Handle space{H5Screate(H5S_SCALAR), H5Sclose};
    H5Handle a{H5Acreate2(file_id_, kTrajectoryAttr, H5T_STD_I32LE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    check(H5Awrite(a.id, H5T_NATIVE_INT32, &layout), path, "cannot write its attributes");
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
    check(H5Dwrite(ds.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.radius.data()), path, "cannot write radius");
    std::vector<std::int64_t> id(n_);
    for (std::size_t i = 0; i < n_; ++i) id[i] = static_cast<std::int64_t>(i);
    H5Handle ids{H5Dcreate2(file_id_, (kGrains + "id").c_str(), H5T_STD_I64LE, nspace.id, lcpl.id, H5P_DEFAULT,
                            H5P_DEFAULT),
                 H5Dclose};
    check(H5Dwrite(ids.id, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, id.data()), path, "cannot write id");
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
    check_id(v.id, path, "cannot create " + g + "/value");
    if (e == 0) {
      H5Handle s{series(file_id_, g + "/step", H5T_STD_I64LE, {}, lcpl.id), H5Dclose};
      H5Handle t{series(file_id_, g + "/time", H5T_IEEE_F64LE, {}, lcpl.id), H5Dclose};
      check(s.id < 0 || t.id < 0 ? -1 : 0, path, "cannot create " + g + "/step and time");
    } else {
      // H5MD: elements sampled together share one step and one time dataset
      check(H5Lcreate_hard(file_id_, (kGrains + "position/step").c_str(), file_id_, (g + "/step").c_str(), H5P_DEFAULT,
                           H5P_DEFAULT),
            path, "cannot link " + g + "/step");
      check(H5Lcreate_hard(file_id_, (kGrains + "position/time").c_str(), file_id_, (g + "/time").c_str(), H5P_DEFAULT,
                           H5P_DEFAULT),
            path, "cannot link " + g + "/time");
    }
  }
  open_datasets();
  frames_ = 0;
  last_step_ = UINT64_MAX;
  steps_.clear();
  times_.clear();
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), path, "cannot flush");
}

void TrajectoryWriter::open_datasets() {
  for (int e = 0; e < 3; ++e) {
    const std::string path = kGrains + kElements[e] + "/value";
    value_[e] = check_id(H5Dopen2(file_id_, path.c_str(), H5P_DEFAULT), file_, "cannot open " + path);
  }
  step_ = check_id(H5Dopen2(file_id_, (kGrains + "position/step").c_str(), H5P_DEFAULT), file_, "cannot open step");
  time_ = check_id(H5Dopen2(file_id_, (kGrains + "position/time").c_str(), H5P_DEFAULT), file_, "cannot open time");
}

namespace {

constexpr int kChildThrew = 86;  // the child's exit code when `work` threw

struct ChildOutcome {
  enum { done, threw, died } how;
  std::string message;  // what `work` returned, what it threw, or how the child died
};

// Runs `work` in a child process and passes back what it returned or threw through a pipe.
// A child that crashes, or has not finished within `limit_s` (then it is killed), "died".
ChildOutcome in_child(const std::function<std::string()>& work, int limit_s) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return {ChildOutcome::threw, std::string("pipe: ") + std::strerror(errno)};
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    return {ChildOutcome::threw, std::string("fork: ") + std::strerror(err)};
  }
  if (pid == 0) {
    ::close(fds[0]);
    std::string msg;
    int rc = 0;
    try {
      msg = work();
    } catch (const std::exception& e) {
      msg = e.what();
      rc = kChildThrew;
    }
    for (std::size_t done = 0; done < msg.size();) {
      const ssize_t n = ::write(fds[1], msg.data() + done, msg.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    // no exit handlers: the parent's HDF5 state (and its open files) must not be touched
    std::_Exit(rc);
  }
  ::close(fds[1]);
  std::string msg;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(limit_s);
  bool timed_out = false;
  for (char chunk[512];;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int r = ::poll(&pfd, 1, static_cast<int>(left.count()));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    const ssize_t n = ::read(fds[0], chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    msg.append(chunk, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) return {ChildOutcome::died, "took longer than " + std::to_string(limit_s) + " s"};
  if (WIFSIGNALED(st)) return {ChildOutcome::died, "crashed (signal " + std::to_string(WTERMSIG(st)) + ")"};
  if (WIFEXITED(st) && WEXITSTATUS(st) == kChildThrew) return {ChildOutcome::threw, msg};
  // another exit code: the C library or a sanitizer found memory corrupted, and ended it
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) return {ChildOutcome::died, "failed (exit " + std::to_string(WEXITSTATUS(st)) + ")"};
  return {ChildOutcome::done, msg};
}

// reads row `row` of an (F, rest...) dataset into `data`
herr_t read_row(hid_t ds, hsize_t row, hid_t type, void* data, const std::vector<hsize_t>& rest) {
  std::vector<hsize_t> start{row}, count{1};
  for (hsize_t r : rest) {
    start.push_back(0);
    count.push_back(r);
  }
  H5Handle fspace{H5Dget_space(ds), H5Sclose};
  if (fspace.id < 0 || H5Sselect_hyperslab(fspace.id, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0) {
    return -1;
  }
  H5Handle mspace{H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose};
  return H5Dread(ds, type, mspace.id, fspace.id, H5P_DEFAULT, data);
}

// the dimensions of a dataset, empty when it has none or they cannot be read
std::vector<hsize_t> dims_of(hid_t ds) {
  H5Handle space{H5Dget_space(ds), H5Sclose};
  const int nd = space.id < 0 ? -1 : H5Sget_simple_extent_ndims(space.id);
  if (nd < 1 || nd > 3) return {};
  std::vector<hsize_t> d(static_cast<std::size_t>(nd));
  if (H5Sget_simple_extent_dims(space.id, d.data(), nullptr) < 0) return {};
  return d;
}

constexpr int kRecoveryLimitS = 600;

}  // namespace

// A resumed run at step S: the frames at steps <= S go into a new file that then replaces
// the one found there. They come from the journal when it holds them all (it is only ever
// appended to, and every frame due before the checkpoint was appended before it); else
// from the old file, read by a child process: HDF5 may crash on a file torn by a kill,
// or fail to flush it and crash when it closes it, so this process never opens it.
void TrajectoryWriter::recover(const Run& run) {
  const std::uint64_t now = run.simulation().step_count();
  const fs::path tmp = temporary_path(file_);
  std::error_code ec;
  fs::remove(tmp, ec);
  if (rebuild_from_journal(run, tmp, now).empty()) {
    commit_file(tmp, file_);
    open_written();
    return;
  }
  fs::remove(tmp, ec);
  std::size_t kept = 0;
  std::string lost = "is missing";
  if (fs::exists(file_, ec)) {
    const ChildOutcome c = in_child(
        [&] {
          std::size_t k = 0;
          const std::string why = copy_frames(run, tmp, now, k);
          return std::to_string(k) + "\n" + why;  // how many frames it kept, why it lost others
        },
        kRecoveryLimitS);
    // a failure to write the new file (a full disk...) is the run's error; the old file stays
    if (c.how == ChildOutcome::threw) fail(file_, "cannot copy its frames: " + c.message);
    lost = "cannot be read: reading it " + c.message;
    if (c.how == ChildOutcome::done) {
      const std::size_t nl = c.message.find('\n');
      kept = std::stoul(c.message.substr(0, nl));
      lost = c.message.substr(nl + 1);
    }
    if (c.how == ChildOutcome::done && lost.empty()) {  // every frame up to `now` is in the new file
      commit_file(tmp, file_);
      open_written();
      return;
    }
  }
  // the old file is set aside unopened; what could be read of it goes on
  const fs::path aside = fs::exists(file_, ec) ? set_aside_rejected(file_) : fs::path();
  recovery_ = file_.string() + " " + lost + "; " +
              (aside.empty() ? std::string() : "set aside as " + aside.filename().string() + ", ");
  if (kept > 0) {
    commit_file(tmp, file_);
    open_written();
    recovery_ += std::to_string(kept) + " frames up to step " + std::to_string(last_step_) +
                 " kept, the trajectory goes on at step " + std::to_string(now);
    return;
  }
  fs::remove(tmp, ec);
  recovery_ += "a new trajectory begins at step " + std::to_string(now);
  create(run, file_);
}

// empty when `kept` frames, the last at step `last_kept`, are all the frames due before
// step `upto` (the frame at `upto` itself the resumed run writes)
std::string TrajectoryWriter::frames_missing(std::size_t kept, std::int64_t last_kept, std::uint64_t upto) const {
  const auto every = static_cast<std::int64_t>(every_);
  const std::int64_t due = kept > 0 ? (last_kept / every + 1) * every : 0;
  if (due >= static_cast<std::int64_t>(upto)) return {};
  return "has no frames from step " + std::to_string(due) + " on (the checkpoint is at step " + std::to_string(upto) + ")";
}

std::string TrajectoryWriter::rebuild_from_journal(const Run& run, const fs::path& into, std::uint64_t upto) {
  const fs::path jp = journal_path(file_);
  const int fd = ::open(jp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "has no journal";
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  JournalHeader h{};
  if (!read_all(fd, &h, sizeof h) || std::memcmp(h.magic, kJournalMagic, 8) != 0 || h.n != n_ || h.spec != spec_id_) {
    return "has a journal of another run";
  }
  create(run, into);
  const std::size_t words = rec_.size();
  std::size_t k = 0;
  std::int64_t last = -1;
  while (read_all(fd, rec_.data(), words * sizeof(double))) {
    std::int64_t step;
    std::uint64_t sum;
    std::memcpy(&step, &rec_[0], sizeof step);
    std::memcpy(&sum, &rec_[words - 1], sizeof sum);
    if (sum != fnv1a64(rec_.data(), (words - 1) * sizeof(double))) break;  // torn: the end
    if (step > static_cast<std::int64_t>(upto)) break;
    if (step <= last) {
      close();
      return "has a journal with its steps out of order";
    }
    for (int e = 0; e < 3; ++e) write_element(k, e, &rec_[kRecordHead + 3 * n_ * static_cast<std::size_t>(e)]);
    write_clock(k, step, rec_[1]);
    last = step;
    ++k;
  }
  const std::string missing = frames_missing(k, last, upto);
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), into, "cannot flush");
  if (!close()) fail(into, "cannot close");
  return missing.empty() ? missing : "has a journal that " + missing.substr(4);
}

std::string TrajectoryWriter::copy_frames(const Run& run, const fs::path& into, std::uint64_t upto, std::size_t& kept) {
  QuietHdf5 quiet;
  kept = 0;
  const std::string name = file_.string();
  if (H5Fis_hdf5(name.c_str()) <= 0) return "is not a readable HDF5 file";
  const hid_t src = H5Fopen(name.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (src < 0) return "does not open";
  // the source's handles are left to the child's exit: it is read only, nothing to flush
  if (H5Aexists(src, kTrajectoryAttr) <= 0) return "is not a trajectory";
  if (read_string_attr(src, "spec_hash") != spec_hash_) return "belongs to another spec";
  hid_t value[3], step, time;
  for (int e = 0; e < 3; ++e) {
    value[e] = H5Dopen2(src, (kGrains + kElements[e] + "/value").c_str(), H5P_DEFAULT);
    if (value[e] < 0) return "lacks its time series";
  }
  step = H5Dopen2(src, (kGrains + "position/step").c_str(), H5P_DEFAULT);
  time = H5Dopen2(src, (kGrains + "position/time").c_str(), H5P_DEFAULT);
  if (step < 0 || time < 0) return "lacks its time series";
  // HDF5 believes what a torn file says (under ASan it was seen to write past the one
  // element asked for: that is why this runs in a child); at least the types are checked
  auto of_type = [](hid_t ds, H5T_class_t cls) {
    H5Handle t{H5Dget_type(ds), H5Tclose};
    return t.id >= 0 && H5Tget_class(t.id) == cls && H5Tget_size(t.id) == 8;
  };
  if (!of_type(step, H5T_INTEGER) || !of_type(time, H5T_FLOAT)) return "has a damaged step or time series";
  for (hid_t v : value) {
    if (!of_type(v, H5T_FLOAT)) return "has a damaged series of grains";
  }
  // a frame counts when its step, its time and its three rows are all there
  std::vector<hsize_t> d = dims_of(step);
  if (d.size() != 1) return "has an unreadable step series";
  hsize_t f = d[0];
  d = dims_of(time);
  if (d.size() != 1) return "has an unreadable time series";
  f = std::min(f, d[0]);
  for (hid_t v : value) {
    d = dims_of(v);
    if (d.size() != 3 || d[1] != n_ || d[2] != 3) return "has frames of another shape";
    f = std::min(f, d[0]);
  }
  std::vector<std::int64_t> steps(f);
  std::vector<double> times(f);
  for (hsize_t k = 0; k < f; ++k) {  // row by row: the series may be longer than f
    if (read_row(step, k, H5T_NATIVE_INT64, &steps[k], {}) < 0) return "has an unreadable step series";
    if (read_row(time, k, H5T_NATIVE_DOUBLE, &times[k], {}) < 0) return "has an unreadable time series";
  }
  create(run, into);
  const auto last = static_cast<std::int64_t>(upto);
  std::string lost;
  hsize_t k = 0;
  for (; k < f && steps[k] <= last; ++k) {
    if ((k > 0 && steps[k] <= steps[k - 1]) || steps[k] < 0) {
      lost = "has steps out of order at frame " + std::to_string(k);
      break;
    }
    bool readable = true;
    for (int e = 0; e < 3 && readable; ++e) {
      double* rows = &rec_[kRecordHead];
      readable = read_row(value[e], k, H5T_NATIVE_DOUBLE, rows, {n_, 3}) >= 0;
      if (readable) write_element(k, e, rows);
    }
    if (!readable) {
      lost = "has an unreadable frame " + std::to_string(k) + " (step " + std::to_string(steps[k]) + ")";
      break;
    }
    write_clock(k, steps[k], times[k]);
  }
  kept = k;
  if (lost.empty()) lost = frames_missing(k, k > 0 ? steps[k - 1] : -1, upto);
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), into, "cannot flush");
  if (!close()) fail(into, "cannot close");
  return lost;
}

// opens a trajectory this process or its child wrote whole and closed, at its end
void TrajectoryWriter::open_written() {
  file_id_ = check_id(H5Fopen(file_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), file_, "does not open");
  open_datasets();
  const auto ds = dims_of(step_), dt = dims_of(time_);
  if (ds.size() != 1 || dt != ds) fail(file_, "has step and time series of different lengths");
  const hsize_t f = ds[0];
  steps_.clear();
  times_.clear();
  std::vector<std::int64_t> steps(f);
  times_.resize(f);
  if (f > 0) {
    check(H5Dread(step_, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, steps.data()), file_, "cannot read its steps");
    check(H5Dread(time_, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, times_.data()), file_, "cannot read its times");
  }
  for (std::int64_t s : steps) steps_.push_back(static_cast<std::uint64_t>(s));
  frames_ = f;
  last_step_ = f > 0 ? steps_.back() : UINT64_MAX;
  write_sidecar();
}

// the journal anew (beside, then renamed over the old one): the header and the frames in
// the open file; then it stays open for appending
void TrajectoryWriter::rewrite_journal() {
  const fs::path jp = journal_path(file_);
  const fs::path tmp = temporary_path(jp);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(file_, "cannot create its journal: " + std::string(std::strerror(errno)));
  try {
    JournalHeader h{};
    std::memcpy(h.magic, kJournalMagic, 8);
    h.n = n_;
    h.spec = spec_id_;
    write_all(fd, &h, sizeof h, tmp);
    for (std::size_t k = 0; k < frames_; ++k) {
      for (int e = 0; e < 3; ++e) {
        check(read_row(value_[e], k, H5T_NATIVE_DOUBLE, &rec_[kRecordHead + 3 * n_ * static_cast<std::size_t>(e)], {n_, 3}),
              file_, "cannot read back frame " + std::to_string(k));
      }
      const auto step = static_cast<std::int64_t>(steps_[k]);
      std::memcpy(&rec_[0], &step, sizeof step);
      rec_[1] = times_[k];
      const std::uint64_t sum = fnv1a64(rec_.data(), (rec_.size() - 1) * sizeof(double));
      std::memcpy(&rec_.back(), &sum, sizeof sum);
      write_all(fd, rec_.data(), rec_.size() * sizeof(double), tmp);
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  commit_file(tmp, jp);
  journal_ = ::open(jp.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (journal_ < 0) fail(file_, "cannot open its journal: " + std::string(std::strerror(errno)));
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
  const std::size_t k = frames_;
  const auto step = static_cast<std::int64_t>(sim.step_count());
  const double time = sim.time();
  std::memcpy(&rec_[0], &step, sizeof step);
  rec_[1] = time;
  for (int e = 0; e < 3; ++e) {
    const auto& a = *xyz[e][0];
    const auto& b = *xyz[e][1];
    const auto& c = *xyz[e][2];
    double* rows = &rec_[kRecordHead + 3 * n_ * static_cast<std::size_t>(e)];
    for (std::size_t i = 0; i < n_; ++i) {
      rows[3 * i] = a[i];
      rows[3 * i + 1] = b[i];
      rows[3 * i + 2] = c[i];
    }
  }
  const std::uint64_t sum = fnv1a64(rec_.data(), (rec_.size() - 1) * sizeof(double));
  std::memcpy(&rec_.back(), &sum, sizeof sum);
  // the journal first: once its record is there, the frame survives whatever happens next
  write_all(journal_, rec_.data(), rec_.size() * sizeof(double), journal_path(file_));
  for (int e = 0; e < 3; ++e) write_element(k, e, &rec_[kRecordHead + 3 * n_ * static_cast<std::size_t>(e)]);
  write_clock(k, step, time);
  check(H5Fflush(file_id_, H5F_SCOPE_GLOBAL), file_, "cannot flush");
  frames_ = k + 1;
  last_step_ = sim.step_count();
  steps_.push_back(last_step_);
  times_.push_back(time);
  write_sidecar();
}

void TrajectoryWriter::write_element(std::size_t k, int e, const double* rows) {
  const std::vector<hsize_t> rest{n_, 3};
  check(write_row(value_[e], k, H5T_NATIVE_DOUBLE, rows, rest), file_,
        std::string("cannot write frame ") + std::to_string(k) + " of " + kElements[e]);
  // frame k of the element as a flat N x 3 dataset (a view, no copy) for XDMF readers
  H5Handle lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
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
void TrajectoryWriter::write_clock(std::size_t k, std::int64_t step, double time) {
  check(write_row(time_, k, H5T_NATIVE_DOUBLE, &time, {}), file_, "cannot write a frame's time");
  check(write_row(step_, k, H5T_NATIVE_INT64, &step, {}), file_, "cannot write a frame's step");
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
