#pragma once
// End-to-end harness: the real chuted on a free loopback port with its own data directory,
// and the real chute client, run as child processes.
#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <httplib.h>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/test_util.hpp"

namespace chute::e2e {

struct Finished {
  int exit_code = -1;  ///< -N: killed by signal N
  std::string out;
  std::string err;
};

/// `program args...` started in the background, its output captured; SIGKILLed at
/// destruction if still running.
class Program {
 public:
  Program(std::string program, const std::vector<std::string>& args);
  ~Program();
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;

  /// Its stderr so far.
  std::string err() const;
  /// Waits for its end (at most `timeout_s`, then SIGKILL); a sanitizer report on its stderr
  /// fails the test.
  Finished wait(double timeout_s = 60);

 private:
  std::string program_;
  std::filesystem::path out_, err_;
  pid_t pid_ = -1;
};

/// Runs `program args...` to its end (at most `timeout_s`, then SIGKILL) and captures its output;
/// a sanitizer report on its stderr fails the test.
Finished run_program(const std::string& program, const std::vector<std::string>& args, double timeout_s = 60);

/// chuted on data_dir, started: the constructor returns once it listens (on a free port) and
/// throws with its log if it does not. stop() and start() again restart it on the same data.
class Daemon {
 public:
  Daemon(std::filesystem::path data_dir, std::vector<std::string> extra_args = {});
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Starts chuted again after stop() and waits until it listens; throws with its log if it does not.
  void start();
  /// Sends `sig` and waits for the exit; returns the exit code (-N for a signal). A sanitizer
  /// report in the log since the last stop() fails the test.
  int stop(int sig = SIGTERM, double timeout_s = 30);
  /// SIGKILL, as a crash.
  void kill9() { stop(SIGKILL); }
  bool running() const { return pid_ > 0; }

  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  const std::filesystem::path& data_dir() const { return data_dir_; }
  std::string log() const;
  httplib::Client client() const;

 private:
  std::filesystem::path data_dir_;
  std::vector<std::string> extra_;
  std::filesystem::path log_file_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::size_t scanned_ = 0;  ///< how much of the log stop() has searched for sanitizer reports
};

/// A Daemon on a fresh temporary folder of its own (the data directory is folder()/data), removed
/// with it: the set-up most tests share.
class TempDaemon : private chute::test::TempDir, public Daemon {
 public:
  explicit TempDaemon(std::vector<std::string> extra_args = {})
      : Daemon(TempDir::path() / "data", std::move(extra_args)) {}
  const std::filesystem::path& folder() const { return TempDir::path(); }
};

/// GET path, expecting `status`; returns the body as JSON.
nlohmann::json get_json(httplib::Client& c, const std::string& path, int status = 200);
/// POST path with a JSON body, expecting `status`.
nlohmann::json post_json(httplib::Client& c, const std::string& path, const std::string& body, int status);
/// A TCP connection to 127.0.0.1:port, or -1.
int connect_loopback(int port);
/// Sends `request` as is to 127.0.0.1:port and returns the whole response.
std::string raw_http(int port, const std::string& request);
/// Polls until done() or the timeout; true when done.
bool wait_for(const std::function<bool()>& done, double timeout_s = 60);
/// Polls the job until its status is final (completed, jammed, not_steady, capped, failed, cancelled).
nlohmann::json wait_final(httplib::Client& c, const std::string& id, double timeout_s = 60);

/// Small specs: `tiny` ends in well under a second; `endless` runs until cancelled.
std::string tiny_spec(int seed, int max_steps = 1500);
/// A tiny spec with a loose steady-state tolerance: steady at t = 2, completed at t = 3.
std::string steady_spec(int seed);
/// tiny_spec that runs to max_steps, with a checkpoint every `every_t` of simulated time.
std::string checkpointed_spec(int seed, int max_steps, double every_t);
std::string endless_spec(int seed);

}  // namespace chute::e2e
