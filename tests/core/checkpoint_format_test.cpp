// The checkpoint file: its H5MD layout, a byte-exact round trip, and one test per way a
// file can be damaged or wrong (docs/checkpoint.md, "Checks on reading"), each refused
// with its own check and a message naming what failed.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>

#include "checkpoint_support.hpp"
#include "chute/io/checkpoint.hpp"

using namespace chute;
using namespace chute::testing;
namespace fs = std::filesystem;

namespace {

// A short run (in the spin-up) with a Probe section, written to DIR/c.h5.
struct Written {
  Spec spec;
  RunState state;
  fs::path file;
};

Written small_checkpoint() {
  Written w;
  w.spec = tiny_chute(1);
  w.spec.numerics.max_steps = 300;
  chute::Run run(w.spec);
  Probe probe;
  probe.ke_ = {1.0, 2.0, 3.0};
  probe.samples_ = 3;
  run.execute();
  w.state = run.export_state();
  w.file = scratch_dir() / "c.h5";
  write_checkpoint(run, w.file, {save_state("probe", probe)});
  return w;
}

// The check that refused the file, and its message.
std::pair<CheckpointCheck, std::string> refusal(const fs::path& file, std::optional<std::uint64_t> hash = {}) {
  try {
    read_checkpoint(file, hash);
  } catch (const CheckpointError& e) {
    return {e.check(), e.what()};
  }
  ADD_FAILURE() << file << " was accepted";
  return {CheckpointCheck::io, ""};
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The exit status and the output (stdout and stderr, as `cmd` redirects them) of a command.
std::pair<int, std::string> run_command(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::string out;
  char buf[4096];
  while (std::size_t k = std::fread(buf, 1, sizeof buf, p)) out.append(buf, k);
  return {pclose(p), out};
}

// The file is refused by the check `want`, with a message that holds `text`.
void expect_refused(const fs::path& file, CheckpointCheck want, const std::string& text,
                    std::optional<std::uint64_t> hash = {}) {
  const auto [check, msg] = refusal(file, hash);
  EXPECT_EQ(check, want) << msg;
  EXPECT_TRUE(contains(msg, text)) << msg;
}

// edits a file in place through HDF5
class Edit {
 public:
  explicit Edit(const fs::path& f) : file_(H5Fopen(f.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) { EXPECT_GE(file_, 0); }
  ~Edit() { H5Fclose(file_); }
  hid_t file() const { return file_; }

  void set_int_attr(const char* name, int v) {
    const hid_t a = H5Aopen(file_, name, H5P_DEFAULT);
    EXPECT_GE(H5Awrite(a, H5T_NATIVE_INT, &v), 0);
    H5Aclose(a);
  }
  // rewrites a float64 dataset's values and recomputes its checksum attribute
  void rewrite_doubles(const char* path, const std::function<void(std::vector<double>&)>& change) {
    const hid_t d = H5Dopen2(file_, path, H5P_DEFAULT);
    const hid_t space = H5Dget_space(d);
    std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    change(v);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    const std::uint64_t sum = fnv1a64(v.data(), v.size() * sizeof(double));
    const hid_t a = H5Aopen(d, "fnv1a64", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_UINT64, &sum);
    H5Aclose(a);
    H5Sclose(space);
    H5Dclose(d);
  }
  // replaces a uint32 dataset by one of `values`, with a correct checksum
  void replace_u32(const char* path, const std::vector<std::uint32_t>& values) {
    H5Ldelete(file_, path, H5P_DEFAULT);
    const hsize_t n = values.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t d = H5Dcreate2(file_, path, H5T_STD_U32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_UINT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    const std::uint64_t sum = fnv1a64(values.data(), values.size() * sizeof(std::uint32_t));
    const hid_t as = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(d, "fnv1a64", H5T_STD_U64LE, as, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_UINT64, &sum);
    H5Aclose(a);
    H5Sclose(as);
    H5Dclose(d);
    H5Sclose(space);
  }

 private:
  hid_t file_;
};

// where a contiguous dataset's bytes start in the file, and how many there are
std::pair<haddr_t, hsize_t> raw_extent(const fs::path& f, const char* path) {
  const hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  const auto out = std::make_pair(H5Dget_offset(d), H5Dget_storage_size(d));
  H5Dclose(d);
  H5Fclose(file);
  return out;
}

std::string read_string_attr(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  H5Aread(a, t, s.data());
  H5Tclose(t);
  H5Aclose(a);
  return s.c_str();
}

}  // namespace

// ---- layout --------------------------------------------------------------------------

TEST(CheckpointFile, HoldsTheH5mdGroupsAndTheChuteGroups) {
  const Written w = small_checkpoint();
  const hid_t f = H5Fopen(w.file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  for (const char* g : {"/h5md", "/h5md/author", "/h5md/creator", "/particles", "/particles/grains",
                        "/particles/grains/box", "/contacts", "/contacts/wall", "/state", "/sampler", "/sampler/probe",
                        "/sampler/profiles", "/sampler/series", "/sampler/steady", "/spec"}) {
    const hid_t group = H5Gopen2(f, g, H5P_DEFAULT);
    ASSERT_GE(group, 0) << g << " is not a group";
    H5Gclose(group);
  }
  // /h5md: version [1, 1], author and creator names
  const hid_t h5md = H5Gopen2(f, "/h5md", H5P_DEFAULT);
  const hid_t va = H5Aopen(h5md, "version", H5P_DEFAULT);
  int version[2] = {0, 0};
  H5Aread(va, H5T_NATIVE_INT, version);
  EXPECT_EQ(version[0], 1);
  EXPECT_EQ(version[1], 1);
  H5Aclose(va);
  H5Gclose(h5md);
  const hid_t creator = H5Gopen2(f, "/h5md/creator", H5P_DEFAULT);
  EXPECT_EQ(read_string_attr(creator, "name"), "chute");
  EXPECT_FALSE(read_string_attr(creator, "version").empty());
  H5Gclose(creator);
  const hid_t author = H5Gopen2(f, "/h5md/author", H5P_DEFAULT);
  EXPECT_FALSE(read_string_attr(author, "name").empty());
  H5Gclose(author);

  // time-dependent elements: step, time and value (1, N[, 3])
  const hsize_t n = w.state.particles.n;
  for (const char* e : {"position", "velocity", "angular_velocity", "force", "torque", "image", "radius", "mass"}) {
    const std::string base = std::string("/particles/grains/") + e;
    for (const char* part : {"/step", "/time", "/value"}) {
      EXPECT_GT(H5Lexists(f, (base + part).c_str(), H5P_DEFAULT), 0) << base << part;
    }
    const hid_t d = H5Dopen2(f, (base + "/value").c_str(), H5P_DEFAULT);
    const hid_t s = H5Dget_space(d);
    hsize_t dims[3] = {0, 0, 0};
    const int rank = H5Sget_simple_extent_dims(s, dims, nullptr);
    EXPECT_EQ(dims[0], 1u) << e;
    EXPECT_EQ(dims[1], n) << e;
    if (rank == 3) {
      EXPECT_EQ(dims[2], 3u) << e;
    }
    H5Sclose(s);
    H5Dclose(d);
  }
  // box: dimension 3, periodic in x only
  const hid_t box = H5Gopen2(f, "/particles/grains/box", H5P_DEFAULT);
  const hid_t da = H5Aopen(box, "dimension", H5P_DEFAULT);
  int dim = 0;
  H5Aread(da, H5T_NATIVE_INT, &dim);
  EXPECT_EQ(dim, 3);
  H5Aclose(da);
  const hid_t ba = H5Aopen(box, "boundary", H5P_DEFAULT);
  const hid_t bt = H5Aget_type(ba);
  const std::size_t width = H5Tget_size(bt);
  std::string b(3 * width, '\0');
  H5Aread(ba, bt, b.data());
  EXPECT_STREQ(b.c_str(), "periodic");
  EXPECT_STREQ(b.c_str() + width, "none");
  H5Tclose(bt);
  H5Aclose(ba);
  H5Gclose(box);
  H5Fclose(f);
}

TEST(CheckpointFile, H5dumpReadsIt) {
  if (std::string(CHUTE_H5DUMP).empty() || !fs::exists(CHUTE_H5DUMP)) {
    GTEST_SKIP() << "h5dump is not installed (Debian: apt-get install hdf5-tools)";
  }
  const Written w = small_checkpoint();
  const std::string cmd = std::string(CHUTE_H5DUMP) + " -H -A " + w.file.string() + " 2>&1";
  const auto [status, out] = run_command(cmd);
  EXPECT_EQ(status, 0) << out;
  for (const char* part : {"GROUP \"h5md\"", "GROUP \"particles\"", "GROUP \"grains\"", "GROUP \"position\"",
                           "DATASET \"value\"", "ATTRIBUTE \"version\"", "GROUP \"contacts\"", "GROUP \"state\"",
                           "GROUP \"sampler\"", "GROUP \"spec\""}) {
    EXPECT_TRUE(contains(out, part)) << part;
  }
}

// An independent reader (h5py) finds the H5MD frame and recomputes every dataset's
// checksum and the file digest as docs/checkpoint.md defines them.
TEST(CheckpointFile, H5pyReadsItAndAgreesOnTheChecksums) {
  const char* python = "/usr/bin/python3";
  if (!fs::exists(python) || std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3 with h5py is not installed (Debian: apt-get install python3-h5py)";
  }
  const Written w = small_checkpoint();
  const fs::path script = w.file.parent_path() / "check.py";
  std::ofstream(script) << R"(import sys, h5py
def fnv1a64(b):
    h = 0xcbf29ce484222325
    for c in b:
        h = ((h ^ c) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h
f = h5py.File(sys.argv[1], "r")
lines = []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset):
        v = obj[()]
        raw = v if isinstance(v, bytes) else v.tobytes()
        assert fnv1a64(raw.rstrip(b"\0") if isinstance(v, bytes) else raw) == obj.attrs["fnv1a64"], name
        lines.append("/%s=%016x\n" % (name, obj.attrs["fnv1a64"]))
f.visititems(visit)
assert "%016x" % fnv1a64("".join(sorted(lines)).encode()) == f.attrs["digest"].decode()
print(f["/particles/grains/position/value"].shape, int(f["/particles/grains/position/step"][0]), len(lines))
)";
  const std::string cmd = std::string(python) + " " + script.string() + " " + w.file.string() + " 2>&1";
  const auto [status, out] = run_command(cmd);
  EXPECT_EQ(status, 0) << out;
  const std::string frame = "(1, " + std::to_string(w.state.particles.n) + ", 3) " + std::to_string(w.state.step);
  EXPECT_TRUE(contains(out, frame)) << out;
}

TEST(CheckpointFile, RoundTripKeepsEveryByte) {
  const Written w = small_checkpoint();
  const Checkpoint ck = read_checkpoint(w.file, spec_hash(w.spec));
  expect_identical(w.state, ck.state);
  EXPECT_EQ(ck.schema, kCheckpointSchema);
  EXPECT_EQ(ck.spec_hash, spec_hash(w.spec));
  EXPECT_EQ(ck.spec.name, w.spec.name);
  EXPECT_EQ(ck.digest.size(), 16u);
  Probe back;
  ck.restore("probe", back);
  EXPECT_EQ(back.ke_, (std::vector<double>{1.0, 2.0, 3.0}));
  EXPECT_EQ(back.samples_, 3);
}

// ---- one test per way a file breaks -----------------------------------------------------

TEST(CheckpointFile, TruncatedFileIsRefused) {
  const Written w = small_checkpoint();
  fs::resize_file(w.file, fs::file_size(w.file) - 1000);
  expect_refused(w.file, CheckpointCheck::truncated, "shorter than HDF5 recorded");
}

TEST(CheckpointFile, EmptyFileIsRefused) {
  const fs::path f = scratch_dir() / "empty.h5";
  std::ofstream(f).close();
  expect_refused(f, CheckpointCheck::truncated, "empty");
}

TEST(CheckpointFile, FileThatIsNotHdf5IsRefused) {
  const fs::path f = scratch_dir() / "text.h5";
  std::ofstream(f) << "{\"this is\": \"not HDF5\"}\n";
  expect_refused(f, CheckpointCheck::unreadable, "not an HDF5 file");
}

TEST(CheckpointFile, FlippedByteInADatasetIsRefused) {
  const Written w = small_checkpoint();
  const auto [offset, bytes] = raw_extent(w.file, "/particles/grains/position/value");
  ASSERT_GT(bytes, 64u);
  std::fstream io(w.file, std::ios::in | std::ios::out | std::ios::binary);
  const std::streamoff at = static_cast<std::streamoff>(offset + bytes / 2 / 8 * 8);  // lowest byte of a double
  io.seekg(at);
  char c = 0;
  io.read(&c, 1);
  c = static_cast<char>(c ^ 0x01);
  io.seekp(at);
  io.write(&c, 1);
  io.close();
  expect_refused(w.file, CheckpointCheck::checksum, "checksum mismatch in /particles/grains/position/value");
}

TEST(CheckpointFile, FileOfAnotherSpecIsRefused) {
  const Written w = small_checkpoint();
  Spec other = w.spec;
  other.name = "another";
  other.protocol.theta = 40;
  expect_refused(w.file, CheckpointCheck::spec_mismatch, "belongs to spec 'ckpt_tiny'", spec_hash(other));
}

TEST(CheckpointFile, FutureSchemaVersionIsRefused) {
  const Written w = small_checkpoint();
  Edit(w.file).set_int_attr("chute_schema_version", kCheckpointSchema + 1);
  expect_refused(w.file, CheckpointCheck::future_schema, "written by a newer chute");
}

TEST(CheckpointFile, FileWithoutSchemaVersionIsNotACheckpoint) {
  const Written w = small_checkpoint();
  {
    Edit e(w.file);
    H5Adelete(e.file(), "chute_schema_version");
  }
  expect_refused(w.file, CheckpointCheck::not_a_checkpoint, "");
}

TEST(CheckpointFile, NonFiniteValueIsRefused) {
  const Written w = small_checkpoint();
  Edit(w.file).rewrite_doubles("/particles/grains/velocity/value",
                               [](std::vector<double>& v) { v[5] = std::numeric_limits<double>::quiet_NaN(); });
  expect_refused(w.file, CheckpointCheck::not_finite, "/particles/grains/velocity/value element 5");
}

TEST(CheckpointFile, DatasetOfTheWrongShapeIsRefused) {
  const Written w = small_checkpoint();
  Edit(w.file).replace_u32("/contacts/offset", std::vector<std::uint32_t>(w.state.particles.n, 0));
  expect_refused(w.file, CheckpointCheck::shape, "/contacts/offset has shape");
}

TEST(CheckpointFile, MissingDatasetIsRefused) {
  const Written w = small_checkpoint();
  {
    Edit e(w.file);
    H5Ldelete(e.file(), "/state/rng_state", H5P_DEFAULT);
  }
  expect_refused(w.file, CheckpointCheck::missing, "/state/rng_state");
}

TEST(CheckpointFile, ContradictoryContactListIsRefused) {
  const Written w = small_checkpoint();
  std::vector<std::uint32_t> offset = w.state.contacts.offset;
  const std::size_t i = offset.size() / 2;
  ASSERT_GT(offset[i - 1], 0u);
  offset[i] = offset[i - 1] - 1;  // grain i - 1 would end before it starts
  Edit(w.file).replace_u32("/contacts/offset", offset);
  expect_refused(w.file, CheckpointCheck::inconsistent, "/contacts/offset decreases at grain " + std::to_string(i - 1));
}

// A write killed half-way leaves only DIR/ckpt-<step>.h5.tmp: it is never taken for a
// checkpoint, and the next Checkpointer removes it.
TEST(CheckpointFile, TornWriteLeavesThePreviousCheckpointInCharge) {
  const Written w = small_checkpoint();
  const fs::path dir = w.file.parent_path();
  fs::rename(w.file, checkpoint_path(dir, w.state.step));
  const fs::path torn = checkpoint_path(dir, w.state.step + 100).string() + ".tmp";
  fs::copy_file(checkpoint_path(dir, w.state.step), torn);
  fs::resize_file(torn, 3000);
  const FoundCheckpoint found = find_latest_checkpoint(dir);
  EXPECT_EQ(found.path, checkpoint_path(dir, w.state.step));
  EXPECT_TRUE(found.rejected.empty());
  Resumed r = resume_from(dir);
  Checkpointer ck(*r.run, CheckpointOptions::from_spec(r.run->spec(), dir));
  EXPECT_FALSE(fs::exists(torn));
}

TEST(CheckpointFile, WriterRefusesANonFiniteStateAndLeavesNoFile) {
  Written w = small_checkpoint();
  w.state.particles.vz[7] = std::numeric_limits<double>::infinity();
  const fs::path f = w.file.parent_path() / "bad.h5";
  try {
    write_checkpoint(w.state, w.spec, f);
    FAIL() << "wrote a non-finite state";
  } catch (const CheckpointError& e) {
    EXPECT_EQ(e.check(), CheckpointCheck::not_finite) << e.what();
  }
  EXPECT_FALSE(fs::exists(f));
  EXPECT_FALSE(fs::exists(f.string() + ".tmp"));
}

TEST(CheckpointFile, DirectoryWithoutAValidFileListsEveryRejection) {
  const Written w = small_checkpoint();
  const fs::path dir = w.file.parent_path();
  fs::rename(w.file, checkpoint_path(dir, 5));
  fs::resize_file(checkpoint_path(dir, 5), 100);
  try {
    find_latest_checkpoint(dir);
    FAIL() << "found a checkpoint";
  } catch (const CheckpointError& e) {
    EXPECT_EQ(e.check(), CheckpointCheck::missing);
    EXPECT_TRUE(contains(e.what(), "ckpt-00000000000000000005.h5")) << e.what();
  }
}

TEST(CheckpointHash, Fnv1aMatchesTheReferenceValues) {
  // published FNV-1a 64 test vectors
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar", 6), 0x85944171f73967e8ULL);
}

// ---- the bed's series ----------------------------------------------------------------

namespace {
bool has_dataset(const fs::path& f, const char* path) {
  const hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const bool there = H5Lexists(file, path, H5P_DEFAULT) > 0;
  H5Fclose(file);
  return there;
}
}  // namespace

// A run that watches the bed stores z0 and the creeping-zone nu beside the rest of the
// series (-1 where not measured) and reads them back bit for bit, NaN where not measured.
TEST(CheckpointFile, AWatchedBedKeepsItsSeriesThroughTheFile) {
  const Written w = small_checkpoint();
  ASSERT_TRUE(w.spec.protocol.watch_bed);
  EXPECT_TRUE(has_dataset(w.file, "/sampler/series/z0"));
  EXPECT_TRUE(has_dataset(w.file, "/sampler/series/nu_creep"));
  std::size_t measured = 0;
  for (double z0 : column(w.state.series, "z0")) measured += z0 >= 0 ? 1 : 0;
  EXPECT_GT(measured, 0u);
  const Checkpoint ck = read_checkpoint(w.file);
  expect_identical(ck.state.series, w.state.series);
  // and into a run: the points carry z0 where it was measured, NaN where not
  const auto run = ck.make_run();
  std::size_t back = 0;
  for (const SeriesPoint& p : run->series()) back += std::isfinite(p.z0) ? 1 : 0;
  EXPECT_EQ(back, measured);
}

// A spec without the bed watch (every spec stored before it existed reads back so) writes no
// bed columns and reads back with them unmeasured: such a checkpoint continues the steady
// test it began with.
TEST(CheckpointFile, ACheckpointWithoutTheBedWatchHasNoBedSeriesAndReadsBackUnwatched) {
  Spec spec = tiny_chute(1);
  spec.protocol.watch_bed = false;
  spec.numerics.max_steps = 300;
  chute::Run run(spec);
  run.execute();
  const fs::path file = scratch_dir() / "unwatched.h5";
  write_checkpoint(run, file);
  EXPECT_FALSE(has_dataset(file, "/sampler/series/z0"));
  EXPECT_FALSE(has_dataset(file, "/sampler/series/nu_creep"));
  const Checkpoint ck = read_checkpoint(file);
  EXPECT_FALSE(ck.spec.protocol.watch_bed);
  EXPECT_EQ(ck.spec_json.find("watch_bed"), std::string::npos) << ck.spec_json;
  auto resumed = ck.make_run();
  ASSERT_FALSE(resumed->series().empty());
  for (const SeriesPoint& p : resumed->series()) {
    EXPECT_TRUE(std::isnan(p.z0));
    EXPECT_TRUE(std::isnan(p.nu_creep));
  }
  EXPECT_EQ(resumed->steady_detector().quantities().size(), steady::protocol_quantities().size());
}

// A file whose spec watches the bed but that lacks the bed's series is refused, naming it.
TEST(CheckpointFile, AWatchedBedWithoutItsSeriesIsRefused) {
  const Written w = small_checkpoint();
  {
    Edit e(w.file);
    H5Ldelete(e.file(), "/sampler/series/nu_creep", H5P_DEFAULT);
  }
  expect_refused(w.file, CheckpointCheck::missing, "/sampler/series/nu_creep");
}
