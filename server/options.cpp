#include "server/options.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <fstream>

namespace chute::server {

const char* const kDaemonUsage =
    "usage: chuted [--data DIR] [--listen HOST:PORT] [--workers K] [--token-file FILE]\n"
    "              [--progress-every S] [--max-body BYTES] [--max-grains N] [--max-time T]\n"
    "              [--max-steps N] [--max-queued N] [--cores N] [--durability full|normal]\n"
    "              [--http-threads N] [--max-connections N] [--header-timeout S]\n"
    "              [--keep-alive-idle S] [--body-timeout S]\n"
    "              [--executor local|slurm] [--slurm-partition P] [--slurm-account A]\n"
    "              [--slurm-time T] [--slurm-poll S] [--slurm-signal S] [--slurm-cpus N]\n"
    "              [--slurm-chute PATH] [--slurm-cancel-grace S] [--slurm-arg ARG]...\n"
    "  --data DIR           event log and job files (default $CHUTE_DATA, else ~/.local/share/chute)\n"
    "  --listen HOST:PORT   default 127.0.0.1:8080; port 0 picks a free one; a non-loopback\n"
    "                       host needs --token-file\n"
    "  --workers K          jobs run at once, sharing the cores (default 1; 0 queues only)\n"
    "  --cores N            cores the workers share (default: all)\n"
    "  --token-file FILE    require 'Authorization: Bearer <first line of FILE>' on every request\n"
    "                       but the dashboard's static files (/ and /dashboard/)\n"
    "  --progress-every S   wall seconds between stored progress events (default 5)\n"
    "  --durability         full: fsync every event (default); normal: survive crashes, not power cuts\n"
    "where jobs run (docs/slurm.md):\n"
    "  --executor E         local: the workers of this process (default); slurm: one Slurm batch\n"
    "                       job per job, the data directory on a filesystem the nodes share;\n"
    "                       --workers then counts batch jobs followed at once (default 64)\n"
    "  --slurm-partition P  sbatch --partition (required with --executor slurm)\n"
    "  --slurm-account A    sbatch --account (default: the user's)\n"
    "  --slurm-time T       sbatch --time, e.g. 30, 4:00:00, 2-00:00 (default: the partition's)\n"
    "  --slurm-poll S       seconds between looks at scontrol and the job's files (default 5)\n"
    "  --slurm-signal S     the run checkpoints S seconds before the time limit (default 120)\n"
    "  --slurm-cpus N       --cpus-per-task of a spec with numerics.threads 0 (default 1)\n"
    "  --slurm-chute PATH   the chute program the batch jobs run (default: beside chuted)\n"
    "  --slurm-cancel-grace S  a cancel signals the run, then scancels after S seconds (default 60)\n"
    "  --slurm-arg ARG      a further sbatch argument, e.g. --slurm-arg --qos=long (repeatable)\n"
    "limits on jobs (past them a submission gets 400 limit_exceeded):\n"
    "  --max-grains N       grains of one job (geometry.N)\n"
    "  --max-time T         simulated time of one job\n"
    "  --max-steps N        steps of one job (numerics.max_steps)\n"
    "  --max-queued N       jobs waiting at once (past it: 503)\n"
    "limits on HTTP clients:\n"
    "  --max-body BYTES     request bodies past this get 413, however framed (default 262144)\n"
    "  --http-threads N     requests answered at once; an open streaming answer holds one (default 16)\n"
    "  --max-connections N  open at once; past it the one waiting longest is closed (default 512)\n"
    "  --header-timeout S   a request line and headers must arrive within S seconds of the\n"
    "                       connection or of their first byte, else 408 and close (default 5)\n"
    "  --keep-alive-idle S  a connection with no new request for S seconds is closed (default 5)\n"
    "  --body-timeout S     a request body must arrive within S seconds of its headers (default 30)\n";

namespace {

template <class T>
T parse_number(const std::string& flag, const std::string& text, T lo, T hi) {
  T v{};
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || p != end || v < lo || v > hi) {
    throw UsageError(flag + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                     text + "'");
  }
  return v;
}

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

// One --slurm-* flag and its value into `s`.
void parse_slurm_option(const std::string& flag, const std::string& v, SlurmOptions& s) {
  // values go to sbatch as one argument each: no white space, nothing empty
  if (v.empty() || v.find_first_of(" \t\n") != std::string::npos) {
    throw UsageError(flag + ": expected one word, got '" + v + "'");
  }
  if (flag == "--slurm-partition") s.partition = v;
  else if (flag == "--slurm-account") s.account = v;
  else if (flag == "--slurm-time") {
    if (v.find_first_not_of("0123456789:-") != std::string::npos) {
      throw UsageError("--slurm-time: expected Slurm's MM, HH:MM:SS or D-HH:MM, got '" + v + "'");
    }
    s.time_limit = v;
  } else if (flag == "--slurm-poll") s.poll_s = parse_number<double>(flag, v, 0.1, 3600.0);
  else if (flag == "--slurm-signal") s.signal_s = parse_number<int>(flag, v, 1, 65535);
  else if (flag == "--slurm-cpus") s.cpus = parse_number<int>(flag, v, 1, 4096);
  else if (flag == "--slurm-chute") s.chute = v;
  else if (flag == "--slurm-cancel-grace") s.cancel_grace_s = parse_number<double>(flag, v, 0.0, 86400.0);
  else if (flag == "--slurm-arg") s.sbatch_args.push_back(v);
  else throw UsageError("unknown argument '" + flag + "'");
}

}  // namespace

std::filesystem::path default_data_dir() {
  if (const std::string d = env("CHUTE_DATA"); !d.empty()) return d;
  if (const std::string x = env("XDG_DATA_HOME"); !x.empty()) return std::filesystem::path(x) / "chute";
  if (const std::string h = env("HOME"); !h.empty()) return std::filesystem::path(h) / ".local/share/chute";
  return "chute-data";
}

bool is_loopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

std::string read_token(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw UsageError("--token-file: cannot read " + file.string());
  std::string line;
  std::getline(in, line);
  auto not_space = [](unsigned char c) { return !std::isspace(c); };
  line.erase(line.begin(), std::find_if(line.begin(), line.end(), not_space));
  line.erase(std::find_if(line.rbegin(), line.rend(), not_space).base(), line.end());
  if (line.size() < 16) throw UsageError("--token-file: the token in " + file.string() + " is shorter than 16 characters");
  return line;
}

DaemonOptions parse_daemon_options(const std::vector<std::string>& args) {
  DaemonOptions o;
  o.service.data_dir = default_data_dir();
  bool workers_given = false;
  std::string slurm_flag;  // the last --slurm-* flag given
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + ": missing value");
      return args[++i];
    };
    if (a == "--data") {
      o.service.data_dir = value();
    } else if (a == "--listen") {
      const std::string& hp = value();
      const auto colon = hp.rfind(':');
      if (colon == std::string::npos || colon == 0) throw UsageError("--listen: expected HOST:PORT, got '" + hp + "'");
      o.host = hp.substr(0, colon);
      if (o.host.size() > 2 && o.host.front() == '[' && o.host.back() == ']') o.host = o.host.substr(1, o.host.size() - 2);
      o.port = parse_number<int>("--listen", hp.substr(colon + 1), 0, 65535);
    } else if (a == "--workers") {
      o.service.workers = parse_number<int>(a, value(), 0, 256);
      workers_given = true;
    } else if (a == "--cores") {
      o.service.cores = parse_number<int>(a, value(), 1, 4096);
    } else if (a == "--token-file") {
      o.token_file = value();
    } else if (a == "--progress-every") {
      o.service.progress_event_s = parse_number<double>(a, value(), 0.01, 3600.0);
    } else if (a == "--max-body") {
      o.front.max_body = parse_number<std::size_t>(a, value(), 1024, std::size_t{64} << 20);
    } else if (a == "--max-grains") {
      o.service.limits.max_grains = parse_number<std::int64_t>(a, value(), 1, std::int64_t{1} << 40);
    } else if (a == "--max-time") {
      o.service.limits.max_sim_time = parse_number<double>(a, value(), 1e-3, 1e12);
    } else if (a == "--max-steps") {
      o.service.limits.max_steps = parse_number<std::uint64_t>(a, value(), 1, UINT64_MAX);
    } else if (a == "--max-queued") {
      o.service.limits.max_queued = parse_number<std::size_t>(a, value(), 1, std::size_t{1} << 30);
    } else if (a == "--http-threads") {
      o.front.threads = parse_number<int>(a, value(), 1, 1024);
    } else if (a == "--max-connections") {
      o.front.max_connections = parse_number<int>(a, value(), 1, 65536);
    } else if (a == "--header-timeout") {
      o.front.header_timeout_s = parse_number<double>(a, value(), 0.1, 3600.0);
    } else if (a == "--keep-alive-idle") {
      o.front.keep_alive_idle_s = parse_number<double>(a, value(), 0.1, 3600.0);
    } else if (a == "--body-timeout") {
      o.front.body_timeout_s = parse_number<double>(a, value(), 0.1, 3600.0);
    } else if (a == "--executor") {
      const std::string& e = value();
      if (e == "local") o.service.executor.kind = ExecutorOptions::Kind::local;
      else if (e == "slurm") o.service.executor.kind = ExecutorOptions::Kind::slurm;
      else throw UsageError("--executor: expected local or slurm, got '" + e + "'");
    } else if (a.rfind("--slurm-", 0) == 0) {
      parse_slurm_option(a, value(), o.service.executor.slurm);
      slurm_flag = a;
    } else if (a == "--durability") {
      const std::string& d = value();
      if (d == "full") o.durability = Durability::full;
      else if (d == "normal") o.durability = Durability::normal;
      else throw UsageError("--durability: expected full or normal, got '" + d + "'");
    } else {
      throw UsageError("unknown argument '" + a + "'");
    }
  }
  SlurmOptions& slurm = o.service.executor.slurm;
  if (o.service.executor.kind == ExecutorOptions::Kind::slurm) {
    if (slurm.partition.empty()) throw UsageError("--executor slurm needs --slurm-partition P");
    if (!workers_given) o.service.workers = 64;
  } else if (!slurm_flag.empty()) {
    throw UsageError(slurm_flag + " needs --executor slurm");
  }
  if (!is_loopback(o.host) && o.token_file.empty()) {
    throw UsageError("--listen " + o.host + " is not a loopback address: give --token-file to require a bearer token");
  }
  return o;
}

}  // namespace chute::server
