// A checkpoint directory (spec.json, ckpt-<step>.h5, newest K kept) and the Checkpointer
// that executes a Run and saves on schedule.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "chute/io/checkpoint.hpp"

namespace chute {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPrefix = "ckpt-";
constexpr const char* kSuffix = ".h5";
constexpr std::size_t kDigits = 20;

// the step of a file named ckpt-<20 digits>.h5
std::optional<std::uint64_t> step_of(const fs::path& p) {
  const std::string name = p.filename().string();
  const std::size_t pre = std::strlen(kPrefix), suf = std::strlen(kSuffix);
  if (name.size() != pre + kDigits + suf || name.compare(0, pre, kPrefix) != 0 ||
      name.compare(pre + kDigits, suf, kSuffix) != 0) {
    return std::nullopt;
  }
  std::uint64_t step = 0;
  for (std::size_t i = pre; i < pre + kDigits; ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    step = step * 10 + static_cast<std::uint64_t>(name[i] - '0');
  }
  return step;
}

void sync(const fs::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd < 0) throw std::runtime_error("cannot open " + p.string() + ": " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw std::runtime_error("fsync of " + p.string() + " failed: " + std::strerror(err));
}

// temporary file, fsync, rename, fsync of the directory
void write_text_atomically(const fs::path& path, const std::string& text) {
  fs::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  sync(tmp, O_RDONLY);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw std::runtime_error("cannot rename " + tmp.string() + ": " + std::strerror(errno));
  }
  sync(path.parent_path().empty() ? fs::path(".") : path.parent_path(), O_RDONLY | O_DIRECTORY);
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

fs::path checkpoint_path(const fs::path& dir, std::uint64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "%s%020llu%s", kPrefix, static_cast<unsigned long long>(step), kSuffix);
  return dir / name;
}

std::vector<fs::path> list_checkpoints(const fs::path& dir) {
  std::vector<std::pair<std::uint64_t, fs::path>> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    if (const auto step = step_of(e.path())) found.emplace_back(*step, e.path());
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<fs::path> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

fs::path set_aside_rejected(const fs::path& file) {
  for (int n = 0; n < 10000; ++n) {
    fs::path aside = file;
    aside += n == 0 ? std::string(".rejected") : ".rejected." + std::to_string(n);
    std::error_code ec;
    if (fs::symlink_status(aside, ec).type() != fs::file_type::not_found) continue;
    // link then unlink: unlike rename, link never replaces a file that appeared meanwhile
    fs::create_hard_link(file, aside, ec);
    if (ec == std::errc::file_exists) continue;
    if (ec) return {};
    fs::remove(file, ec);
    return aside;
  }
  return {};
}

std::optional<Spec> read_directory_spec(const fs::path& dir) {
  const fs::path p = dir / "spec.json";
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_spec(ss.str());
}

FoundCheckpoint find_latest_checkpoint(const fs::path& dir, std::optional<std::uint64_t> expected_spec_hash) {
  FoundCheckpoint found;
  for (const fs::path& p : list_checkpoints(dir)) {
    try {
      found.checkpoint = read_checkpoint(p, expected_spec_hash);
      found.path = p;
      return found;
    } catch (const CheckpointError& e) {
      found.rejected.push_back(Rejected{p, e.what()});
    }
  }
  std::string why = found.rejected.empty() ? "the directory holds no ckpt-*.h5 file" : "every file was refused:";
  for (const Rejected& r : found.rejected) why += "\n  " + r.reason;
  throw CheckpointError(CheckpointCheck::missing, dir.string(), "no valid checkpoint: " + why);
}

Resumed resume_from(const fs::path& dir) {
  const std::optional<Spec> spec = read_directory_spec(dir);
  FoundCheckpoint found = find_latest_checkpoint(dir, spec ? std::optional(spec_hash(*spec)) : std::nullopt);
  for (const Rejected& r : found.rejected) set_aside_rejected(r.path);
  Resumed out;
  out.run = found.checkpoint.make_run();
  out.checkpoint = std::move(found.checkpoint);
  out.path = std::move(found.path);
  out.rejected = std::move(found.rejected);
  return out;
}

CheckpointOptions CheckpointOptions::from_spec(const Spec& spec, fs::path dir) {
  CheckpointOptions o;
  o.dir = std::move(dir);
  o.every_t = spec.checkpoint.every_t;
  o.every_wall_s = spec.checkpoint.every_wall_s;
  o.keep = spec.checkpoint.keep;
  return o;
}

// ---- Checkpointer ----------------------------------------------------------------------

Checkpointer::Checkpointer(Run& run, CheckpointOptions options) : run_(run), opt_(std::move(options)) {
  if (!(opt_.every_t > 0) || !(opt_.every_wall_s > 0) || opt_.keep < 1) {
    throw std::invalid_argument("checkpoint options: every_t and every_wall_s must be > 0, keep >= 1");
  }
  fs::create_directories(opt_.dir);
  const std::uint64_t hash = spec_hash(run_.spec());
  if (const std::optional<Spec> held = read_directory_spec(opt_.dir)) {
    if (spec_hash(*held) != hash) {
      throw std::runtime_error(opt_.dir.string() + " holds the checkpoints of spec '" + held->name +
                               "', not of this run's spec '" + run_.spec().name + "'");
    }
  } else {
    write_text_atomically(opt_.dir / "spec.json", spec_to_json(run_.spec()));
  }
  const std::uint64_t step = run_.simulation().step_count();
  const std::vector<fs::path> held = list_checkpoints(opt_.dir);
  if (!held.empty() && *step_of(held.front()) > step) {
    throw std::runtime_error(opt_.dir.string() + " already holds a checkpoint at step " +
                             std::to_string(*step_of(held.front())) + ", later than this run's step " +
                             std::to_string(step) + ": continue it with `chute resume` or use an empty directory");
  }
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(opt_.dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 7 && name.compare(name.size() - 7, 7, ".h5.tmp") == 0) fs::remove(e.path(), ec);
  }
  prune();
  if (fs::exists(checkpoint_path(opt_.dir, step))) saved_step_ = step;
  const double every_steps = std::max(1.0, std::round(opt_.every_t / run_.dt()));
  next_step_ = step + static_cast<std::uint64_t>(every_steps);
  last_save_ns_.store(now_ns());
  armed_.store(step > 0);
  run_.add_observer(this);
}

Checkpointer::~Checkpointer() = default;

void Checkpointer::add_section(StateSection section) { sections_.push_back(std::move(section)); }

void Checkpointer::set_event_handler(std::function<void(const CheckpointEvent&)> handler) {
  handler_ = std::move(handler);
}

void Checkpointer::emit(const CheckpointEvent& e) {
  if (handler_) handler_(e);
}

// A break must not come at step 0 unless the run stops there: Run::execute treats a run
// at step 0 as fresh and would record the first series point again. Breaks for the wall
// clock are therefore armed only once the run has taken a step.
void Checkpointer::on_phase(Phase, const Simulation& sim) {
  if (sim.step_count() > 0) break_.store(true);  // the phase before this one has ended
}

void Checkpointer::on_progress(const Progress& p) {
  if (p.step > 0) armed_.store(true);
}

void Checkpointer::on_series(const SeriesPoint&) {
  if (run_.simulation().step_count() >= next_step_) break_.store(true);
}

void Checkpointer::save() {
  const std::uint64_t step = run_.simulation().step_count();
  last_save_ns_.store(now_ns());
  const double every_steps = std::max(1.0, std::round(opt_.every_t / run_.dt()));
  next_step_ = step + static_cast<std::uint64_t>(every_steps);
  if (step == saved_step_) return;
  const fs::path path = checkpoint_path(opt_.dir, step);
  try {
    CheckpointInfo info = write_checkpoint(run_, path, sections_);
    saved_step_ = step;
    ++written_;
    last_ = info;
    emit(CheckpointEvent{CheckpointEvent::Kind::written, path, "", std::move(info)});
  } catch (const CheckpointError& e) {
    emit(CheckpointEvent{CheckpointEvent::Kind::failed, path, e.what(), {}});
  }
  prune();
}

void Checkpointer::prune() {
  const std::vector<fs::path> held = list_checkpoints(opt_.dir);
  for (std::size_t k = static_cast<std::size_t>(opt_.keep); k < held.size(); ++k) {
    std::error_code ec;
    if (fs::remove(held[k], ec)) emit(CheckpointEvent{CheckpointEvent::Kind::removed, held[k], "", {}});
  }
}

Status Checkpointer::execute(const std::atomic<bool>* stop) {
  if (run_.simulation().step_count() == 0 && run_.series().empty()) save();
  last_save_ns_.store(now_ns());

  // watches the caller's stop flag and the wall clock; only ever asks for a break
  std::atomic<bool> finished{false};
  const auto wall_ns = static_cast<std::int64_t>(std::min(opt_.every_wall_s, 1e9) * 1e9);
  std::thread watcher([&] {
    while (!finished.load()) {
      const bool wall_due = armed_.load() && now_ns() - last_save_ns_.load() >= wall_ns;
      if ((stop && stop->load()) || wall_due) break_.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  struct Join {
    std::atomic<bool>& done;
    std::thread& t;
    ~Join() {
      done.store(true);
      t.join();
    }
  } join{finished, watcher};

  for (;;) {
    break_.store(false);
    const Status status = run_.execute(&break_);
    if (status != Status::interrupted) {
      if (status != Status::failed) save();
      return status;
    }
    save();  // a step boundary: the next execute() continues exactly from here
    if (stop && stop->load()) return status;
    run_.clear_interrupt();
  }
}

}  // namespace chute
