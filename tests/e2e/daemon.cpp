#include "e2e/daemon.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef CHUTE_E2E_WITHOUT_GTEST
#include <gtest/gtest.h>
#endif

#include <chrono>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace chute::e2e {

namespace {

using Clock = std::chrono::steady_clock;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// fork + exec with stdout and stderr to files; the child dies with the test process.
pid_t spawn(const std::string& program, const std::vector<std::string>& args, const std::filesystem::path& out,
            const std::filesystem::path& err) {
  std::vector<std::string> argv_s{program};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_s{"OMP_WAIT_POLICY=passive"};  // idle OpenMP threads sleep: 2 shared cores
  for (char** e = environ; *e; ++e) {
    if (std::string(*e).rfind("OMP_WAIT_POLICY=", 0) != 0) env_s.emplace_back(*e);
  }
  std::vector<char*> envp;
  for (auto& e : env_s) envp.push_back(e.data());
  envp.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int e = out == err ? o : open(err.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int in = open("/dev/null", O_RDONLY);
    dup2(in, 0);
    dup2(o, 1);
    dup2(e, 2);
    execve(program.c_str(), argv.data(), envp.data());
    _exit(127);
  }
  return pid;
}

// Waits for the child; returns its exit code (-N for signal N), or nothing at the timeout.
std::optional<int> reap(pid_t pid, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    int st = 0;
    const pid_t r = waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    if (Clock::now() > end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// The first sanitizer report in a child's output, with what follows it (a stack), or "".
// A sanitizer build's child may print one and go on (a leak at exit, a killed process):
// the test that started it fails on it whatever the exit code.
std::string sanitizer_report(const std::string& text) {
  std::size_t at = std::string::npos;
  for (const char* mark : {"ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "WARNING: ThreadSanitizer",
                           ": runtime error: "}) {
    at = std::min(at, text.find(mark));
  }
  if (at == std::string::npos) return "";
  const std::size_t line = text.rfind('\n', at);
  return text.substr(line == std::string::npos ? 0 : line + 1, 6000);
}

// Fails the running test with the report of `who`; a program without tests (the soak,
// built with CHUTE_E2E_WITHOUT_GTEST) prints it.
void fail_on_report(const std::string& who, const std::string& text) {
  const std::string report = sanitizer_report(text);
  if (report.empty()) return;
#ifdef CHUTE_E2E_WITHOUT_GTEST
  std::fprintf(stderr, "%s: sanitizer report:\n%s\n", who.c_str(), report.c_str());
#else
  ADD_FAILURE() << who << ": sanitizer report:\n" << report;
#endif
}

}  // namespace

Program::Program(std::string program, const std::vector<std::string>& args) : program_(std::move(program)) {
  char tmpl[] = "/tmp/chute-e2e-out-XXXXXX";
  const int fd = mkstemp(tmpl);
  close(fd);
  out_ = tmpl;
  err_ = std::string(tmpl) + ".err";
  pid_ = spawn(program_, args, out_, err_);
}

Program::~Program() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    reap(pid_, 10);
  }
  std::error_code ec;
  std::filesystem::remove(out_, ec);
  std::filesystem::remove(err_, ec);
}

std::string Program::err() const { return slurp(err_); }

Finished Program::wait(double timeout_s) {
  std::optional<int> code = reap(pid_, timeout_s);
  if (!code) {
    kill(pid_, SIGKILL);
    code = reap(pid_, 10);
  }
  pid_ = -1;
  Finished f{code.value_or(-SIGKILL), slurp(out_), slurp(err_)};
  fail_on_report(program_, f.err);
  return f;
}

Finished run_program(const std::string& program, const std::vector<std::string>& args, double timeout_s) {
  return Program(program, args).wait(timeout_s);
}

Daemon::Daemon(std::filesystem::path data_dir, std::vector<std::string> extra_args)
    : data_dir_(std::move(data_dir)), extra_(std::move(extra_args)), log_file_(data_dir_.string() + ".log") {
  start();
}

Daemon::~Daemon() {
  if (pid_ > 0) stop(SIGKILL);
  std::error_code ec;
  std::filesystem::remove(log_file_, ec);
}

std::string Daemon::log() const { return slurp(log_file_); }

void Daemon::start() {
  std::error_code ec;
  const auto offset = std::filesystem::exists(log_file_) ? std::filesystem::file_size(log_file_, ec) : 0;
  std::vector<std::string> args{"--data", data_dir_.string(), "--listen", "127.0.0.1:0", "--progress-every", "0.1"};
  args.insert(args.end(), extra_.begin(), extra_.end());
  pid_ = spawn(CHUTED_BIN, args, log_file_, log_file_);
  const std::regex listening("listening on http://127\\.0\\.0\\.1:([0-9]+)");
  const auto end = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < end) {
    const std::string text = log().substr(offset);
    std::smatch m;
    if (std::regex_search(text, m, listening)) {
      port_ = std::stoi(m[1]);
      return;
    }
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      pid_ = -1;
      throw std::runtime_error("chuted exited at start:\n" + text);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  throw std::runtime_error("chuted did not start listening:\n" + log().substr(offset));
}

int Daemon::stop(int sig, double timeout_s) {
  if (pid_ <= 0) return -1;
  kill(pid_, sig);
  std::optional<int> code = reap(pid_, timeout_s);
  if (!code) {
    kill(pid_, SIGKILL);
    code = reap(pid_, 10);
  }
  pid_ = -1;
  const std::string text = log();
  fail_on_report("chuted", text.substr(std::min(scanned_, text.size())));
  scanned_ = text.size();
  return code.value_or(-SIGKILL);
}

httplib::Client Daemon::client() const {
  httplib::Client c("127.0.0.1", port_);
  c.set_connection_timeout(5, 0);
  c.set_read_timeout(30, 0);
  c.set_keep_alive(true);  // a connection per request overflows the listen backlog of 5 under load
  c.set_tcp_nodelay(true);
  return c;
}

nlohmann::json get_json(httplib::Client& c, const std::string& path, int status) {
  auto r = c.Get(path);
  if (!r) throw std::runtime_error("GET " + path + ": " + httplib::to_string(r.error()));
  if (r->status != status) {
    throw std::runtime_error("GET " + path + ": status " + std::to_string(r->status) + ": " + r->body);
  }
  return nlohmann::json::parse(r->body);
}

nlohmann::json post_json(httplib::Client& c, const std::string& path, const std::string& body, int status) {
  auto r = c.Post(path, body, "application/json");
  if (!r) throw std::runtime_error("POST " + path + ": " + httplib::to_string(r.error()));
  if (r->status != status) {
    throw std::runtime_error("POST " + path + ": status " + std::to_string(r->status) + ": " + r->body);
  }
  return nlohmann::json::parse(r->body);
}

int connect_loopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

std::string raw_http(int port, const std::string& request) {
  const int fd = connect_loopback(port);
  if (fd < 0) throw std::runtime_error("connect failed");
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  std::string response;
  char buf[4096];
  for (;;) {
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    response.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  return response;
}

bool wait_for(const std::function<bool()>& done, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

nlohmann::json wait_final(httplib::Client& c, const std::string& id, double timeout_s) {
  nlohmann::json job;
  const bool ended = wait_for(
      [&] {
        job = get_json(c, "/v1/jobs/" + id);
        const std::string s = job["status"];
        return s == "completed" || s == "jammed" || s == "not_steady" || s == "capped" || s == "failed" ||
               s == "cancelled";
      },
      timeout_s);
  if (!ended) throw std::runtime_error("job " + id + " did not end: " + job.dump());
  return job;
}

std::string tiny_spec(int seed, int max_steps) {
  return R"({"seed":)" + std::to_string(seed) +
         R"(,"geometry":{"W":3,"Lx":6,"N":150},"material":{"kn":1e4},)"
         R"("protocol":{"t_start":1,"t_transient_max":2,"t_sample":1,"steady_window":0.5},)"
         R"("numerics":{"threads":1,"max_steps":)" +
         std::to_string(max_steps) + "}}";
}

std::string steady_spec(int seed) {
  nlohmann::json j = nlohmann::json::parse(tiny_spec(seed, 8000));
  j["protocol"]["t_transient_max"] = 3;
  j["protocol"]["steady_tol"] = 0.9;
  j["protocol"]["bed_z0_tol"] = 100;  // the bed watched, as loosely as the rest
  j["protocol"]["bed_nu_tol"] = 0.99;
  return j.dump();
}

std::string checkpointed_spec(int seed, int max_steps, double every_t) {
  nlohmann::json j = nlohmann::json::parse(tiny_spec(seed, max_steps));
  j["protocol"]["t_transient_max"] = 40;  // max_steps ends it
  j["protocol"]["t_sample"] = 40;
  j["checkpoint"] = {{"every_t", every_t}};
  return j.dump();
}

std::string endless_spec(int seed) {
  return R"({"seed":)" + std::to_string(seed) +
         R"(,"geometry":{"W":3,"Lx":6,"N":150},"material":{"kn":1e4},)"
         R"("protocol":{"t_start":1,"t_transient_max":40000,"t_sample":40000,"steady_window":0.5},)"
         R"("numerics":{"threads":1,"max_steps":50000000}})";
}

}  // namespace chute::e2e
