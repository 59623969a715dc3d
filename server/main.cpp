// chuted: the job daemon. Serves the /v1 API on one address and runs the queued jobs.
#include <fcntl.h>
#include <pthread.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <thread>

#include "server/campaigns.hpp"
#include "server/http_api.hpp"
#include "server/http_front.hpp"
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

// Every open connection holds a descriptor: raise the soft limit towards the hard one so
// that max_connections fit with the store's and the jobs' files.
void raise_descriptor_limit(int max_connections) {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) != 0) return;
  const rlim_t want = static_cast<rlim_t>(max_connections) + 256;
  if (lim.rlim_cur >= want) return;
  lim.rlim_cur = lim.rlim_max == RLIM_INFINITY ? want : std::min(want, lim.rlim_max);
  ::setrlimit(RLIMIT_NOFILE, &lim);
  if (lim.rlim_cur < want) {
    std::fprintf(stderr, "chuted: warning: %llu open files allowed, --max-connections %d needs about %llu\n",
                 static_cast<unsigned long long>(lim.rlim_cur), max_connections,
                 static_cast<unsigned long long>(want));
  }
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

  if (opt.service.executor.kind == ExecutorOptions::Kind::slurm) {
    SlurmOptions& slurm = opt.service.executor.slurm;
    std::error_code ec;
    if (slurm.chute.empty()) {
      // the chute beside this chuted: installed side by side, or build/server and build/client
      const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
      for (const auto& p : {self / "chute", self.parent_path() / "client" / "chute"}) {
        if (slurm.chute.empty() && std::filesystem::is_regular_file(p, ec)) slurm.chute = p;
      }
    }
    slurm.chute = std::filesystem::absolute(slurm.chute, ec);
    if (slurm.chute.empty() || ::access(slurm.chute.c_str(), X_OK) != 0) {
      std::fprintf(stderr, "chuted: --executor slurm: no chute program to run in the batch jobs%s%s; give --slurm-chute PATH\n",
                   slurm.chute.empty() ? "" : " at ", slurm.chute.c_str());
      return kExitUsage;
    }
    opt.service.data_dir = std::filesystem::absolute(opt.service.data_dir, ec);  // the batch jobs' working directories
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
    std::fprintf(stderr, "chuted: %s: %lld events, %zu queued jobs, %d workers, executor %s\n",
                 opt.service.data_dir.c_str(), static_cast<long long>(m.log_position), m.queued, opt.service.workers,
                 opt.service.executor.kind == ExecutorOptions::Kind::slurm ? "slurm" : "local");

    raise_descriptor_limit(opt.front.max_connections);
    HttpServer svr(opt.front);
    CampaignService campaigns(store, service);
    campaigns.start();
    HttpOptions http{opt.front.max_body, token};
    http.campaigns = &campaigns;
    install_api(svr, service, http);
    const int port = svr.bind(opt.host, opt.port);
    if (port < 0) {
      std::fprintf(stderr, "chuted: cannot listen on %s:%d: %s\n", opt.host.c_str(), opt.port, std::strerror(errno));
      campaigns.shutdown();
      service.shutdown();
      return kExitFailure;
    }
    std::fprintf(stderr, "chuted: listening on http://%s:%d\n", opt.host.c_str(), port);

    // the signal thread; a stop() before serve() runs is kept
    std::thread signal_thread([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      if (sig == SIGUSR1) return;
      std::fprintf(stderr, "chuted: %s, shutting down\n", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      svr.stop();
    });
    const bool served = svr.serve();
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
