#include "server/slurm_executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chute/io/atomic_file.hpp"
#include "chute/spec/spec.hpp"
#include "server/events.hpp"
#include "server/job_json.hpp"
#include "server/run_source.hpp"
#include "server/sha256.hpp"

extern char** environ;

namespace chute::server {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kResultFile = "result.json";       // published, as the local executor does
constexpr const char* kRunResult = "run-result.json";    // written by chute in the batch job
constexpr const char* kProgressFile = "progress.json";
constexpr const char* kProvisionalFile = "provisional.json";  // written by --provisional-file
constexpr const char* kExitFile = "run.exit";
constexpr const char* kSpecFile = "slurm-spec.json";
constexpr const char* kScriptFile = "slurm-job.sh";
constexpr int kChuteStopped = 9;    // chute's exit code for a run stopped by a signal (checkpointed)
constexpr int kChuteFailed = 8;     // the run failed; its result holds the diagnostic
constexpr double kCommandTimeoutS = 60;

void log_line(const std::string& line) {
  const std::string text = "chuted: " + line + "\n";
  std::fwrite(text.data(), 1, text.size(), stderr);
  std::fflush(stderr);
}

struct CommandResult {
  int rc = -1;  // exit code; -1: could not start or timed out
  std::string out;  // stdout and stderr
};

// Runs argv[0] (looked up in PATH) with argv, with signals unblocked, its output captured,
// killed after `timeout_s`.
CommandResult run_command(const std::vector<std::string>& argv, double timeout_s = kCommandTimeoutS) {
  CommandResult r;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    r.out = "pipe failed";
    return r;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);  // chuted blocks SIGTERM in its threads
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int err = posix_spawnp(&pid, args[0], &fa, &attr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  ::close(fds[1]);
  if (err != 0) {
    ::close(fds[0]);
    r.out = "cannot run " + argv[0] + ": " + std::strerror(err);
    return r;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool timed_out = false;
  char buf[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) < 0 && errno != EINTR) break;
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n == 0) break;
    if (n > 0) r.out.append(buf, static_cast<std::size_t>(n));
    else if (errno != EINTR && errno != EAGAIN) break;
  }
  ::close(fds[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (timed_out) r.out += "\n(" + argv[0] + " did not answer within " + std::to_string(timeout_s) + " s)";
  else r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  while (!r.out.empty() && (r.out.back() == '\n' || r.out.back() == ' ')) r.out.pop_back();
  return r;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return {};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The last line of the batch job's output that says something: why chute stopped.
std::string output_tail(const fs::path& file) {
  std::istringstream in(slurp(file));
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return last;
}

// run.exit: what the batch job's chute exited with, in which Slurm job and attempt.
struct RunExit {
  std::string slurm_job;
  int restart = 0;
  int code = -1;
};
std::optional<RunExit> read_run_exit(const fs::path& dir) {
  std::istringstream in(slurp(dir / kExitFile));
  RunExit e;
  if (!(in >> e.slurm_job >> e.restart >> e.code)) return std::nullopt;
  return e;
}

// progress.json, written by `chute run --progress-file`
struct RunProgress {
  Progress p{Phase::spinup, 0, 0, 0, 0, 0, -1, 0, 0};
  std::vector<std::pair<Phase, ev::At>> phases;  // each phase begun by the batch job's chute, in order
};
std::optional<RunProgress> read_progress(const fs::path& file) {
  const std::string text = slurp(file);
  if (text.empty()) return std::nullopt;
  try {
    const json j = json::parse(text);
    RunProgress r;
    const std::optional<Phase> phase = phase_from(j.at("phase").get<std::string>());
    if (!phase) return std::nullopt;
    r.p = Progress{*phase,
                   j.at("t").get<double>(),
                   j.at("t_target").get<double>(),
                   j.at("step").get<std::uint64_t>(),
                   j.at("fraction").get<double>(),
                   j.at("steps_per_s").get<double>(),
                   j.at("eta_s").get<double>(),
                   j.at("ke_per_grain").get<double>(),
                   j.at("q_star").get<double>()};
    for (const json& b : j.value("phases", json::array())) {
      if (const std::optional<Phase> ph = phase_from(b.at("phase").get<std::string>())) {
        r.phases.emplace_back(*ph, ev::At{b.at("step").get<std::uint64_t>(), b.at("t").get<double>()});
      }
    }
    return r;
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

class SlurmExecutor : public Executor {
 public:
  explicit SlurmExecutor(SlurmOptions o) : opt_(std::move(o)) {}
  const char* name() const override { return "slurm"; }
  void run(int worker, JobHost& host) override;

 private:
  SlurmOptions opt_;
};

// One job followed through Slurm: the state of the follow, kept by the worker's thread.
class Follow {
 public:
  Follow(const SlurmOptions& opt, int worker, JobHost& host)
      : opt_(opt), worker_(worker), host_(host), id_(host.job().id), dir_(host.dir()),
        known_(host.job().checkpoints), slurm_job_(host.job().slurm_job),
        last_event_(std::chrono::steady_clock::now()) {
    const Job& j = host.job();
    at_ = {j.progress.step, j.progress.t};
    running_ = j.status == JobStatus::running || j.status == JobStatus::cancelling;
    threads_ = j.threads;
    if (j.starts > 0 || j.resumes > 0) {
      phase_index_ = static_cast<int>(phase_from(j.progress.phase).value_or(Phase::spinup));
    }
  }

  void run();

 private:
  bool submit();
  std::optional<SlurmJobState> query(bool& unknown);
  void sync_files();
  void on_running(const SlurmJobState& s);
  void begin_run();  // the started or resumed event
  // the batch job is over: publish its outcome, or submit it again; true when the job ended
  bool on_final(const std::optional<SlurmJobState>& s);
  void cancel();
  // the job ends cancelled; `e`: how the batch job's chute ended, when it did
  void end_cancelled(const std::optional<RunExit>& e);
  void publish(const RunExit& e, bool cancelled);
  void fail(const std::string& reason, ev::Cause cause);
  std::string describe(const std::optional<SlurmJobState>& s) const;
  // the run's provisional result (provisional.json) with the job id, when it has written a
  // new one since the last poll; empty otherwise (the service keeps the one it has)
  std::string provisional_result();

  const SlurmOptions& opt_;
  int worker_;
  JobHost& host_;
  std::string id_;
  fs::path dir_;
  std::vector<CheckpointRef> known_;  // the job's checkpoint list as its events have it
  int phase_index_ = -1;  // the latest phase the job's events report (Phase as int), -1: none
  std::string slurm_job_;
  std::chrono::steady_clock::time_point last_event_;
  ev::At at_;
  bool running_ = false;  // the log says running (started/resumed since the last suspension)
  int restarts_ = -1;     // Slurm's restart count when last seen running
  int threads_ = 0;
  int fruitless_ = 0;     // submissions in a row that ended without a new checkpoint
  std::uint64_t newest_step_ = 0;
  fs::file_time_type provisional_seen_{};
};

std::string Follow::provisional_result() {
  std::error_code ec;
  const fs::path file = dir_ / kProvisionalFile;
  const fs::file_time_type t = fs::last_write_time(file, ec);
  if (ec || t == provisional_seen_) return {};
  try {
    std::string text = result_text(json::parse(slurp(file)), id_, true).text;
    provisional_seen_ = t;
    return text;
  } catch (const std::exception&) {
    return {};  // written atomically, so this is a file being replaced: try at the next poll
  }
}

bool Follow::submit() {
  Spec spec = parse_spec(host_.job().spec_json);
  if (threads_ <= 0) threads_ = spec.numerics.threads > 0 ? spec.numerics.threads : std::max(1, opt_.cpus);
  spec.numerics.threads = threads_;
  fs::create_directories(dir_);
  write_file_atomically(dir_ / kSpecFile, spec_to_json(spec) + "\n");
  write_file_atomically(dir_ / kScriptFile, slurm_batch_script(dir_, opt_.chute, id_));
  std::vector<std::string> argv = {"sbatch",
                                   "--parsable",
                                   "--job-name=chute-" + id_,
                                   "--partition=" + opt_.partition,
                                   "--cpus-per-task=" + std::to_string(threads_),
                                   "--ntasks=1",
                                   "--nodes=1",
                                   "--requeue",
                                   "--open-mode=append",
                                   "--signal=B:TERM@" + std::to_string(opt_.signal_s),
                                   "--chdir=" + dir_.string(),
                                   "--output=" + (dir_ / "slurm-%j.out").string()};
  if (!opt_.account.empty()) argv.push_back("--account=" + opt_.account);
  if (!opt_.time_limit.empty()) argv.push_back("--time=" + opt_.time_limit);
  argv.insert(argv.end(), opt_.sbatch_args.begin(), opt_.sbatch_args.end());
  argv.push_back((dir_ / kScriptFile).string());
  // a batch job of this job that chuted submitted but did not record (it died in between)
  const CommandResult found = run_command({"squeue", "-h", "--name=chute-" + id_, "--states=PENDING,RUNNING", "-o", "%i"});
  const CommandResult r = found.rc == 0 && !found.out.empty() ? found : run_command(argv);
  // --parsable: "JOBID" or "JOBID;CLUSTER"; squeue: one id a line
  const std::string sid = r.out.substr(0, r.out.find_first_of(";\n"));
  if (r.rc != 0 || sid.empty() || sid.find_first_not_of("0123456789_") != std::string::npos) {
    fail("slurm: sbatch refused the job: " + (r.out.empty() ? "exit " + std::to_string(r.rc) : r.out),
         ev::Cause::infrastructure);
    return false;
  }
  slurm_job_ = sid;
  restarts_ = -1;
  log_line("job " + id_ + ": submitted as Slurm job " + sid);
  return host_.append_retrying({ev::slurm_submitted(sid, opt_.partition, threads_)});
}

std::optional<SlurmJobState> Follow::query(bool& unknown) {
  unknown = false;
  const CommandResult r = run_command({"scontrol", "show", "job", "-o", slurm_job_});
  if (r.rc == 0) {
    if (auto s = parse_scontrol_job(r.out)) return s;
  }
  // slurmctld forgets a job MinJobAge seconds after its end
  if (r.out.find("Invalid job id") != std::string::npos) unknown = true;
  else log_line("job " + id_ + ": cannot ask Slurm about job " + slurm_job_ + ": " + r.out);
  return std::nullopt;
}

std::string Follow::describe(const std::optional<SlurmJobState>& s) const {
  if (!s) return "Slurm job " + slurm_job_ + " (no longer known to slurmctld)";
  return "Slurm job " + slurm_job_ + " " + s->state + " (reason " + s->reason + ", exit code " + s->exit_code + ")";
}

void Follow::sync_files() {
  // checkpoints: the list follows the directory
  const std::vector<std::string> on_disk = checkpoint_files(dir_);
  std::vector<NewEvent> evs;
  for (auto it = known_.begin(); it != known_.end();) {
    if (std::find(on_disk.begin(), on_disk.end(), it->file) != on_disk.end()) {
      ++it;
      continue;
    }
    std::error_code ec;
    evs.push_back(fs::exists(dir_ / (it->file + ".rejected"), ec)
                      ? ev::checkpoint_rejected(it->file, "failed verification at a resume in the batch job")
                      : ev::checkpoint_removed(it->file));
    it = known_.erase(it);
  }
  for (auto f = on_disk.rbegin(); f != on_disk.rend(); ++f) {  // oldest first
    const bool listed = std::any_of(known_.begin(), known_.end(), [&](const CheckpointRef& c) { return c.file == *f; });
    if (listed) continue;
    if (const std::optional<CheckpointRef> ref = checkpoint_ref(dir_ / *f)) {
      evs.push_back(ev::checkpoint_written(ref->file, {ref->step, ref->t}, ref->checksum));
      known_.push_back(*ref);
      if (ref->step > newest_step_) {
        newest_step_ = ref->step;
        fruitless_ = 0;
      }
    }
  }
  // progress: phases as they change, progress events throttled like the local workers'
  if (const std::optional<RunProgress> rp = read_progress(dir_ / kProgressFile); rp && running_) {
    // phases come in order: each one later than the last reported is new
    for (const auto& [phase, at] : rp->phases) {
      if (static_cast<int>(phase) <= phase_index_) continue;
      evs.push_back(ev::phase_changed(phase, at));
      if (phase == Phase::sampling) evs.push_back(ev::steady_reached(at));
      phase_index_ = static_cast<int>(phase);
    }
    at_ = {rp->p.step, rp->p.t};
    host_.set_live(rp->p, provisional_result());
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_event_).count() >= host_.progress_event_s()) {
      evs.push_back(ev::progress(rp->p));
      last_event_ = now;
    }
  }
  if (!evs.empty()) host_.append_retrying(evs);
}

void Follow::on_running(const SlurmJobState& s) {
  if (running_ && restarts_ >= 0 && s.restarts > restarts_) {
    // requeued and running again between two polls
    sync_files();  // the checkpoint written at the requeue's signal
    host_.append_retrying({ev::suspended("slurm: requeued (restart " + std::to_string(s.restarts) + ")")});
    running_ = false;
  }
  restarts_ = s.restarts;
  if (!running_) begin_run();
}

void Follow::begin_run() {
  // called before the poll's sync_files: the checkpoints known are those the run began from
  const Job j = host_.current();
  const std::optional<std::string> from = known_.empty() ? std::nullopt : std::optional(known_.back().file);
  if (j.starts == 0 && j.resumes == 0) {
    host_.append_retrying({ev::started(worker_, threads_)});
  } else {
    const CheckpointRef* newest = known_.empty() ? nullptr : &known_.back();
    const ev::At at = newest ? ev::At{newest->step, newest->t} : ev::At{};
    host_.append_retrying({ev::resumed(worker_, threads_, from, at, static_cast<Phase>(std::max(0, phase_index_)))});
  }
  running_ = true;
}

void Follow::fail(const std::string& reason, ev::Cause cause) {
  log_line("job " + id_ + ": " + reason);
  host_.append_retrying({ev::failed(reason, at_, cause)});
}

void Follow::publish(const RunExit& e, bool cancelled) {
  const std::string text = slurp(dir_ / kRunResult);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& x) {
    if (cancelled) {
      host_.append_retrying({ev::finished(Status::interrupted, at_)});
      return;
    }
    fail("slurm: job " + e.slurm_job + " ended without a readable " + kRunResult + ": " + x.what(),
         ev::Cause::infrastructure);
    return;
  }
  const Status status = status_from(doc.value("status", std::string())).value_or(Status::failed);
  const bool unfinished = status == Status::interrupted || status == Status::running;
  const ResultText result = result_text(doc, id_, unfinished);
  const std::string& published = result.text;
  const bool provisional = result.provisional;
  write_file_atomically(dir_ / kResultFile, published);
  std::vector<NewEvent> end;
  if (const std::optional<RunProgress> rp = read_progress(dir_ / kProgressFile)) {
    Progress p = rp->p;
    at_ = {p.step, p.t};
    p.steps_per_s = 0;
    if (!unfinished) {
      p.t_target = p.t;
      p.fraction = 1;
      p.eta_s = 0;
    }
    end.push_back(ev::progress(p));
  }
  end.push_back(ev::result_published(kResultFile, published.size(), sha256_hex(published), provisional));
  const std::string diagnostic = doc.value("diagnostic", json()).is_string() ? doc["diagnostic"].get<std::string>() : "";
  if (unfinished) end.push_back(ev::finished(Status::interrupted, at_));
  else if (status == Status::failed) end.push_back(ev::failed(diagnostic.empty() ? "run failed" : diagnostic, at_));
  else end.push_back(ev::finished(status, at_));
  host_.append_retrying(end);
}

void Follow::cancel() {
  // signal the batch shell: chute writes a final checkpoint and its partial result
  run_command({"scancel", "--batch", "--signal=TERM", slurm_job_});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(opt_.cancel_grace_s);
  std::optional<SlurmJobState> s;
  bool unknown = false;
  bool cancelled_pending = false;
  for (;;) {
    s = query(unknown);
    if (unknown || (s && slurm_state_final(s->state))) break;
    if (s && s->state == "PENDING") {
      run_command({"scancel", slurm_job_});
      cancelled_pending = true;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      log_line("job " + id_ + ": Slurm job " + slurm_job_ + " did not stop within the cancel grace; scancel");
      run_command({"scancel", slurm_job_});
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  sync_files();
  const std::optional<RunExit> e = read_run_exit(dir_);
  end_cancelled(e && e->slurm_job == slurm_job_ && !cancelled_pending ? e : std::nullopt);
}

void Follow::end_cancelled(const std::optional<RunExit>& e) {
  if (e && (e->code == 0 || e->code == kChuteFailed)) {
    publish(*e, false);  // it ended before the signal came
  } else if (e && e->code == kChuteStopped) {
    publish(*e, true);  // the partial result of the stopped run
  } else {
    host_.append_retrying({ev::finished(Status::interrupted, at_)});
  }
}

bool Follow::on_final(const std::optional<SlurmJobState>& s) {
  const std::optional<RunExit> e = read_run_exit(dir_);
  const bool this_run = e && e->slurm_job == slurm_job_ && (!s || e->restart == s->restarts);
  if (this_run && !running_) begin_run();  // it ran between two polls
  sync_files();
  if (this_run && (e->code == 0 || e->code == kChuteFailed)) {
    publish(*e, false);
    return true;
  }
  const std::string what = describe(s);
  const std::string state = s ? s->state : "";
  if (state == "CANCELLED") {  // scancel outside chuted: cancelled, as a cancel through the API
    log_line("job " + id_ + ": " + what + ": cancelled in Slurm");
    host_.append_retrying({ev::cancel_requested()});
    end_cancelled(this_run ? e : std::nullopt);
    return true;
  }
  std::string reason = "slurm: " + what;
  if (this_run) reason += "; chute exited " + std::to_string(e->code);
  const std::string tail = output_tail(dir_ / ("slurm-" + slurm_job_ + ".out"));
  if (!tail.empty()) reason += ": " + tail;
  // chute ended with an exit code that says why: the job ends so
  if (this_run && e->code != kChuteStopped) {
    fail(reason, ev::Cause::simulation);
    return true;
  }
  // chute was stopped before its end (time limit, preemption), or its batch job ended without
  // chute's exit (a lost node, a launch that failed, a requeue that did not run again):
  // continue from the newest checkpoint in a new batch job, unless that keeps making no progress
  if (++fruitless_ >= 3) {
    fail(reason + "; three batch jobs in a row ended without a new checkpoint", ev::Cause::infrastructure);
    return true;
  }
  log_line("job " + id_ + ": " + what + ": submitting it again to continue from its newest checkpoint");
  if (running_) {
    host_.append_retrying({ev::suspended("slurm: " + what)});
    running_ = false;
  }
  return !submit();
}

void Follow::run() {
  if (slurm_job_.empty()) {
    if (host_.cancel_asked()) {  // cancelled before it reached Slurm
      host_.append_retrying({ev::finished(Status::interrupted, at_)});
      return;
    }
    if (!submit()) return;
  }
  for (;;) {
    if (host_.cancel_asked()) {
      cancel();
      return;
    }
    if (host_.stop_asked()) return;  // chuted stops; the batch job goes on and is found again at the next start
    bool unknown = false;
    const std::optional<SlurmJobState> s = query(unknown);
    if (s && s->state == "RUNNING") {
      on_running(*s);
    } else if (s && running_ && (s->state == "PENDING" || s->state == "REQUEUED" || s->state == "REQUEUE_HOLD")) {
      sync_files();
      host_.append_retrying({ev::suspended("slurm: requeued (" + s->state + ", reason " + s->reason + ")")});
      running_ = false;
    }
    if (unknown || (s && slurm_state_final(s->state))) {
      if (on_final(s)) return;
      continue;
    }
    sync_files();
    host_.wait(opt_.poll_s);
  }
}

void SlurmExecutor::run(int worker, JobHost& host) {
  Follow f(opt_, worker, host);
  try {
    f.run();
  } catch (const std::exception& e) {
    // a job directory that cannot be written, a spec that no longer parses
    log_line("job " + host.job().id + ": " + e.what());
    host.append_retrying({ev::failed(std::string("slurm executor: ") + e.what(), {}, ev::Cause::infrastructure)});
  }
}

}  // namespace

std::optional<SlurmJobState> parse_scontrol_job(const std::string& line) {
  SlurmJobState s;
  std::istringstream in(line);
  std::string tok;
  bool found = false;
  while (in >> tok) {
    const auto eq = tok.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = tok.substr(0, eq), value = tok.substr(eq + 1);
    if (key == "JobState") {
      s.state = value;
      found = true;
    } else if (key == "Reason") {
      s.reason = value;
    } else if (key == "ExitCode") {
      s.exit_code = value;
    } else if (key == "Restarts") {
      s.restarts = std::atoi(value.c_str());
    }
  }
  if (!found) return std::nullopt;
  return s;
}

bool slurm_state_final(const std::string& state) {
  for (const char* s : {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "PREEMPTED", "BOOT_FAIL",
                        "DEADLINE", "OUT_OF_MEMORY", "SPECIAL_EXIT"}) {
    if (state == s) return true;
  }
  return false;
}

std::string slurm_batch_script(const fs::path& dir, const fs::path& chute, const std::string& job_id) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# chuted's batch job for job "
    << job_id
    << ": runs it, or continues it from its newest checkpoint.\n"
       "# SIGTERM (--signal before the time limit, a requeue, a preemption, a cancel) reaches chute,\n"
       "# which writes a final checkpoint and exits 9. run.exit: SLURM_JOB_ID RESTART_COUNT EXIT.\n"
       "cd "
    << shell_quote(dir.string())
    << " || exit 4\n"
       "CHUTE="
    << shell_quote(chute.string())
    << "\n"
       "pid=\n"
       "trap '[ -n \"$pid\" ] && kill -TERM \"$pid\" 2>/dev/null' TERM USR1\n"
       "launch() {\n"
       "  \"$CHUTE\" \"$@\" -o run-result.json --quiet --progress-file progress.json \\\n"
       "    --provisional-file provisional.json &\n"
       "  pid=$!\n"
       "  wait \"$pid\"; rc=$?\n"
       "  # a trapped signal ends wait early (128+N) while chute writes its checkpoint: wait again,\n"
       "  # until chute's own status comes (127: it was already collected)\n"
       "  while [ \"$rc\" -gt 128 ]; do wait \"$pid\"; r=$?; [ \"$r\" -eq 127 ] && break; rc=$r; done\n"
       "}\n"
       "rc=11\n"
       "if compgen -G 'ckpt-*.h5' >/dev/null; then launch resume .; fi\n"
       "if [ \"$rc\" -eq 11 ]; then launch run "
    << kSpecFile
    << " --checkpoint-dir .; fi\n"
       "echo \"${SLURM_JOB_ID:-0} ${SLURM_RESTART_COUNT:-0} $rc\" > run.exit.tmp && mv -f run.exit.tmp run.exit\n"
       "exit \"$rc\"\n";
  return s.str();
}

std::unique_ptr<Executor> make_executor(const ExecutorOptions& options) {
  if (options.kind == ExecutorOptions::Kind::slurm) return std::make_unique<SlurmExecutor>(options.slurm);
  return nullptr;
}

}  // namespace chute::server
