// A checkpoint directory (spec.json, ckpt-<step>.h5, newest K kept) and the Checkpointer
// that executes a Run and saves on schedule.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "chute/io/checkpoint.hpp"

#include "chute/io/atomic_file.hpp"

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
  return parse_stored_spec(ss.str());
}

namespace {

// The newest file in `dir` that passes verification (of the spec with `hash`, when given);
// `found.path` stays empty when none does. Every newer file that failed is in `rejected`.
FoundCheckpoint scan(const fs::path& dir, std::optional<std::uint64_t> hash) {
  FoundCheckpoint found;
  for (const fs::path& p : list_checkpoints(dir)) {
    try {
      found.checkpoint = read_checkpoint(p, hash);
      found.path = p;
      return found;
    } catch (const CheckpointError& e) {
      found.rejected.push_back(Rejected{p, e.what()});
    }
  }
  return found;
}

// Continues from what scan found, with the refused files set aside under unique
// *.rejected names so that nothing tries them again.
Resumed continue_from(FoundCheckpoint found) {
  for (const Rejected& r : found.rejected) set_aside_rejected(r.path);
  Resumed out;
  if (!found.path.empty()) out.run = found.checkpoint.make_run();
  out.checkpoint = std::move(found.checkpoint);
  out.path = std::move(found.path);
  out.rejected = std::move(found.rejected);
  return out;
}

}  // namespace

FoundCheckpoint find_latest_checkpoint(const fs::path& dir, std::optional<std::uint64_t> expected_spec_hash) {
  FoundCheckpoint found = scan(dir, expected_spec_hash);
  if (!found.path.empty()) return found;
  std::string why = found.rejected.empty() ? "the directory holds no ckpt-*.h5 file" : "every file was refused:";
  for (const Rejected& r : found.rejected) why += "\n  " + r.reason;
  throw CheckpointError(CheckpointCheck::missing, dir.string(), "no valid checkpoint: " + why);
}

Resumed resume_from(const fs::path& dir) {
  const std::optional<Spec> spec = read_directory_spec(dir);
  return continue_from(find_latest_checkpoint(dir, spec ? std::optional(spec_hash(*spec)) : std::nullopt));
}

Resumed open_or_resume(const Spec& spec, const fs::path& dir) {
  Resumed out = continue_from(scan(dir, spec_hash(spec)));
  if (!out.run) out.run = std::make_unique<Run>(spec);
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
    write_file_atomically(opt_.dir / "spec.json", spec_to_json(run_.spec()));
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
  // a fresh run is saved at its first boundary (step 0); one continued, every_t from here
  const double every_steps = std::max(1.0, std::round(opt_.every_t / run_.dt()));
  next_step_ = (step == 0 && run_.series().empty()) ? 0 : step + static_cast<std::uint64_t>(every_steps);
  last_save_ns_ = now_ns();
  wall_ns_ = static_cast<std::int64_t>(std::min(opt_.every_wall_s, 1e9) * 1e9);
  run_.add_observer(this);
}

Checkpointer::~Checkpointer() = default;

void Checkpointer::add_section(std::string name, Checkpointable& observer) {
  sections_.emplace_back(std::move(name), &observer);
}

void Checkpointer::set_event_handler(std::function<void(const CheckpointEvent&)> handler) {
  handler_ = std::move(handler);
}

void Checkpointer::emit(const CheckpointEvent& e) {
  if (handler_) handler_(e);
}

// A phase has begun: the state at the next boundary is saved. (At step 0 the fresh run's
// first boundary saves anyway.)
void Checkpointer::on_phase(Phase, const Simulation&) { phase_due_ = true; }

std::uint64_t Checkpointer::next_boundary(std::uint64_t) const { return next_step_; }

// Saves when the schedule's step is reached, a phase has begun, or every_wall_s of wall
// time has passed since the last save; a boundary the file already holds is not saved twice.
void Checkpointer::on_boundary(const Simulation& sim) {
  const bool wall_due = now_ns() - last_save_ns_ >= wall_ns_;
  if (sim.step_count() >= next_step_ || phase_due_ || wall_due) save();
}

// The run has stopped (at the end, at the cap, or because it was asked to): its last state
// is saved so that it can continue. A failed run is not.
void Checkpointer::on_end(Status status, const Simulation&) {
  if (status != Status::failed) save();
}

void Checkpointer::save() {
  const std::uint64_t step = run_.simulation().step_count();
  last_save_ns_ = now_ns();
  phase_due_ = false;
  const double every_steps = std::max(1.0, std::round(opt_.every_t / run_.dt()));
  next_step_ = step + static_cast<std::uint64_t>(every_steps);
  if (step == saved_step_) return;
  const fs::path path = checkpoint_path(opt_.dir, step);
  try {
    std::vector<ObserverState> sections;
    for (const auto& [name, observer] : sections_) sections.push_back(save_state(name, *observer));
    CheckpointInfo info = write_checkpoint(run_, path, sections);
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

}  // namespace chute
