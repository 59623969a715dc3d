// chuted: the job daemon. Serves the /v1 API on one address and runs the queued jobs.
#include <fcntl.h>
#include <pthread.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <httplib.h>
#include <thread>

#include "server/campaigns.hpp"
#include "server/http_api.hpp"
#include "server/job_service.hpp"
#include "server/options.hpp"
#include "server/sqlite_store.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// Holds an exclusive lock on DIR/chuted.lock so that two daemons never share a data directory.
int lock_data_dir(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "chuted.lock";
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    std::fprintf(stderr, "chuted: cannot open %s: %s\n", file.c_str(), std::strerror(errno));
    return -1;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    std::fprintf(stderr, "chuted: %s is in use by another chuted\n", dir.c_str());
    ::close(fd);
    return -1;
  }
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace chute::server;
  DaemonOptions opt;
  std::string token;
  try {
    const std::vector<std::string> args(argv + 1, argv + argc);
    if (!args.empty() && (args[0] == "-h" || args[0] == "--help")) {
      std::printf("%s", kDaemonUsage);
      return kExitOk;
    }
    opt = parse_daemon_options(args);
    if (!opt.token_file.empty()) token = read_token(opt.token_file);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "chuted: %s\n%s", e.what(), kDaemonUsage);
    return kExitUsage;
  }

  // SIGTERM and SIGINT go to the signal thread only; the other threads inherit the mask
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  std::error_code ec;
  std::filesystem::create_directories(opt.service.data_dir / "jobs", ec);
  if (ec) {
    std::fprintf(stderr, "chuted: cannot create %s: %s\n", opt.service.data_dir.c_str(), ec.message().c_str());
    return kExitFailure;
  }
  const int lock_fd = lock_data_dir(opt.service.data_dir);
  if (lock_fd < 0) return kExitFailure;

  try {
    SqliteEventStore store(opt.service.data_dir / "events.sqlite", opt.durability);
    JobService service(store, opt.service);
    service.start();
    const Metrics m = service.metrics();
    std::fprintf(stderr, "chuted: %s: %lld events, %zu queued jobs, %d workers\n", opt.service.data_dir.c_str(),
                 static_cast<long long>(m.log_position), m.queued, opt.service.workers);

    httplib::Server svr;
    const int http_threads = opt.http_threads;
    svr.new_task_queue = [http_threads] { return new httplib::ThreadPool(static_cast<std::size_t>(http_threads)); };
    CampaignService campaigns(store, service);
    campaigns.start();
    HttpOptions http{opt.max_body, token};
    http.campaigns = &campaigns;
    install_api(svr, service, http);
    // Debian's library listens with a backlog of 5, so a burst of new connections overflows
    // it and waits a second for the SYN to be retried; keep the socket to raise the backlog.
    // Only SO_REUSEADDR: the library's default SO_REUSEPORT would let a second daemon share the port.
    int listen_fd = -1;
    svr.set_socket_options([&listen_fd](int sock) {
      const int yes = 1;
      ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      listen_fd = sock;
    });
    int port = opt.port;
    if (port == 0) {
      port = svr.bind_to_any_port(opt.host);
    } else if (!svr.bind_to_port(opt.host, port)) {
      port = -1;
    }
    if (port < 0) {
      std::fprintf(stderr, "chuted: cannot listen on %s:%d\n", opt.host.c_str(), opt.port);
      campaigns.shutdown();
      service.shutdown();
      return kExitFailure;
    }
    if (listen_fd >= 0) ::listen(listen_fd, 256);  // on a listening socket, Linux updates the backlog
    std::fprintf(stderr, "chuted: listening on http://%s:%d\n", opt.host.c_str(), port);

    // the signal thread: stop() is lost if it comes before the server runs, so wait for that
    std::atomic<bool> serving_done{false};
    std::thread signal_thread([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      if (sig == SIGUSR1) return;
      std::fprintf(stderr, "chuted: %s, shutting down\n", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      while (!svr.is_running() && !serving_done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      svr.stop();
    });
    const bool served = svr.listen_after_bind();
    serving_done = true;
    pthread_kill(signal_thread.native_handle(), SIGUSR1);
    signal_thread.join();
    campaigns.shutdown();
    service.shutdown();
    std::fprintf(stderr, "chuted: stopped\n");
    return served ? kExitOk : kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chuted: %s\n", e.what());
    return kExitFailure;
  }
}
