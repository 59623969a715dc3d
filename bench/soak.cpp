// Soak test of the daemon (not part of CI): random kill -9 of chuted while clients submit
// and poll and jobs run, then a check of what survived.
//
//   chute_soak [--kills N] [--clients N] [--jobs-per-client N] [--seed S]
//              [--min-gap S] [--max-gap S] [--steps N] [--dir DIR]
//   (defaults: 100 kills, 8 clients, 6 jobs each, seed 1, gaps of 0.3 to 1.5 s, jobs of
//   3000 steps of 150 grains with a checkpoint about every 250 steps)
//
// Each client thread submits small checkpointed jobs (distinct seeds) and polls jobs and
// event pages; connection errors while the daemon is down are retried. The main thread
// kills the daemon with SIGKILL after a random gap and restarts it, --kills times. Then,
// with the daemon up, every job is waited for, and the run passes only if
//   - every acknowledged submission (201 or 200) is a job of the daemon,
//   - every job's event stream has versions 1, 2, 3, ... without a gap and increasing
//     positions, with exactly one `submitted` and one `started`,
//   - no job failed, and every finished job's result, less its timing and id, equals the
//     result of the same spec run by a second daemon that is never interrupted.
// Prints the figures as JSON on stdout; exit code 0 when every check passed.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "e2e/daemon.hpp"

using chute::e2e::Daemon;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  int kills = 100;
  int clients = 8;
  int jobs_per_client = 6;
  unsigned seed = 1;
  double min_gap_s = 0.3;
  double max_gap_s = 1.5;
  int steps = 3000;
  fs::path dir;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "chute_soak: " << why
            << "\nusage: chute_soak [--kills N] [--clients N] [--jobs-per-client N] [--seed S] [--min-gap S]"
               " [--max-gap S] [--steps N] [--dir DIR]\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage("missing value after " + a);
    const std::string v = argv[++i];
    try {
      if (a == "--kills") o.kills = std::stoi(v);
      else if (a == "--clients") o.clients = std::stoi(v);
      else if (a == "--jobs-per-client") o.jobs_per_client = std::stoi(v);
      else if (a == "--seed") o.seed = static_cast<unsigned>(std::stoul(v));
      else if (a == "--min-gap") o.min_gap_s = std::stod(v);
      else if (a == "--max-gap") o.max_gap_s = std::stod(v);
      else if (a == "--steps") o.steps = std::stoi(v);
      else if (a == "--dir") o.dir = v;
      else usage("unknown option " + a);
    } catch (const std::logic_error&) {
      usage("bad value for " + a + ": " + v);
    }
  }
  if (o.kills < 0 || o.clients < 1 || o.jobs_per_client < 1 || o.steps < 1 || !(o.min_gap_s > 0) || o.max_gap_s < o.min_gap_s) {
    usage("counts must be positive and 0 < --min-gap <= --max-gap");
  }
  return o;
}

// `steps` steps of 150 grains with a checkpoint every 0.2 time units (about 250 steps)
int g_steps = 3000;
std::string job_spec(int seed) { return chute::e2e::checkpointed_spec(seed, g_steps, 0.2); }

json physics(json result) {
  result.erase("performance");
  result.erase("job");
  return result;
}

bool final_status(const std::string& s) {
  return s == "completed" || s == "jammed" || s == "not_steady" || s == "capped" || s == "failed" ||
         s == "cancelled";
}

// Where the daemon is now: clients read the port under this lock between restarts.
struct Target {
  std::mutex mu;
  int port = 0;
  int get() {
    std::lock_guard l(mu);
    return port;
  }
  void set(int p) {
    std::lock_guard l(mu);
    port = p;
  }
};

httplib::Client client_for(int port) {
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(1, 0);
  c.set_read_timeout(5, 0);
  return c;
}

// All events of a job, page by page; empty optional when the daemon did not answer.
std::optional<std::vector<json>> all_events(httplib::Client& c, const std::string& id) {
  std::vector<json> out;
  std::int64_t after = 0;
  for (;;) {
    auto r = c.Get("/v1/jobs/" + id + "/events?limit=1000&after=" + std::to_string(after));
    if (!r || r->status != 200) return std::nullopt;
    const json page = json::parse(r->body);
    if (page["events"].empty()) return out;
    for (const json& e : page["events"]) out.push_back(e);
    after = out.back()["version"].get<std::int64_t>();
  }
}

// Why the stream is not contiguous (or, with `ended`, does not hold one submitted and one
// started event); empty when it is.
std::string stream_problem(const std::vector<json>& events, bool ended) {
  std::int64_t position = 0;
  int submitted = 0, started = 0;
  for (std::size_t k = 0; k < events.size(); ++k) {
    const json& e = events[k];
    if (e["version"].get<std::int64_t>() != static_cast<std::int64_t>(k + 1)) {
      return "version " + e["version"].dump() + " at index " + std::to_string(k);
    }
    if (e["position"].get<std::int64_t>() <= position) return "position not increasing at version " + e["version"].dump();
    position = e["position"].get<std::int64_t>();
    submitted += e["type"] == "submitted";
    started += e["type"] == "started";
  }
  if (ended && (submitted != 1 || started != 1)) {
    return std::to_string(submitted) + " submitted and " + std::to_string(started) + " started events";
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  g_steps = opt.steps;
  signal(SIGPIPE, SIG_IGN);
  const fs::path dir = opt.dir.empty() ? fs::temp_directory_path() / ("chute-soak-" + std::to_string(getpid())) : opt.dir;
  fs::create_directories(dir);
  const auto t0 = Clock::now();

  Daemon d(dir / "data", {"--workers", "1"});
  d.start();
  Target target;
  target.set(d.port());

  std::mutex mu;
  std::map<std::string, int> acknowledged;  // id -> seed
  std::atomic<int> submit_attempts{0}, submit_errors{0}, polls{0}, poll_errors{0}, live_gaps{0};
  std::atomic<bool> done{false};
  // submissions spread over the expected length of the kill schedule
  const double period_s = std::max(1.0, opt.kills * 0.5 * (opt.min_gap_s + opt.max_gap_s) + 0.3 * opt.kills);
  std::vector<std::thread> clients;
  for (int c = 0; c < opt.clients; ++c) {
    clients.emplace_back([&, c] {
      std::mt19937 rng(opt.seed * 7919u + static_cast<unsigned>(c));
      int next = 0;
      std::vector<std::string> mine;
      while (!done.load()) {
        auto http = client_for(target.get());
        const double since = std::chrono::duration<double>(Clock::now() - t0).count();
        const double due = period_s * (next + static_cast<double>(c) / opt.clients) / opt.jobs_per_client;
        if (next < opt.jobs_per_client && since >= due) {
          const int seed = 100000 + c * 1000 + next;
          ++submit_attempts;
          auto r = http.Post("/v1/jobs", job_spec(seed), "application/json");
          if (r && (r->status == 201 || r->status == 200)) {
            const std::string id = json::parse(r->body)["id"];
            std::lock_guard l(mu);
            acknowledged[id] = seed;
            mine.push_back(id);
            ++next;
          } else {
            ++submit_errors;
          }
        } else if (!mine.empty()) {
          const std::string& id = mine[rng() % mine.size()];
          ++polls;
          auto r = http.Get("/v1/jobs/" + id);
          auto events = all_events(http, id);
          if (!r || r->status != 200 || !events) {
            ++poll_errors;
          } else if (!stream_problem(*events, false).empty()) {
            ++live_gaps;
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20 + rng() % 80));
      }
    });
  }

  std::mt19937 rng(opt.seed);
  std::uniform_real_distribution<double> gap(opt.min_gap_s, opt.max_gap_s);
  int kills = 0;
  double down_s = 0;
  for (; kills < opt.kills; ++kills) {
    std::this_thread::sleep_for(std::chrono::duration<double>(gap(rng)));
    const auto k0 = Clock::now();
    d.kill9();
    d.start();
    target.set(d.port());
    down_s += std::chrono::duration<double>(Clock::now() - k0).count();
    if ((kills + 1) % 10 == 0) std::cerr << "chute_soak: " << kills + 1 << " kills\n";
  }
  // let every client finish its submissions, then stop them
  const auto submit_deadline = Clock::now() + std::chrono::seconds(120);
  for (;;) {
    std::size_t n;
    {
      std::lock_guard l(mu);
      n = acknowledged.size();
    }
    if (n >= static_cast<std::size_t>(opt.clients * opt.jobs_per_client) || Clock::now() > submit_deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  done = true;
  for (auto& t : clients) t.join();
  const double soak_s = std::chrono::duration<double>(Clock::now() - t0).count();

  // the uninterrupted reference, on the same specs
  Daemon reference(dir / "reference", {"--workers", "1"});
  reference.start();
  auto rc = reference.client();
  std::map<std::string, std::string> ref_id;
  for (const auto& [id, seed] : acknowledged) {
    ref_id[id] = chute::e2e::post_json(rc, "/v1/jobs", job_spec(seed), 201)["id"];
  }

  auto c = d.client();
  json failures = json::array();
  int finished = 0, identical = 0, events_checked = 0, resumes = 0, interrupted_jobs = 0;
  const json listing = chute::e2e::get_json(c, "/v1/jobs?limit=1000");
  std::set<std::string> listed;
  for (const json& j : listing["jobs"]) listed.insert(j["id"].get<std::string>());
  for (const std::string& id : listed) {
    const json j = chute::e2e::wait_final(c, id, 600);
    const std::string status = j["status"];
    resumes += j["resumes"].get<int>();
    interrupted_jobs += j["resumes"].get<int>() > 0;
    if (!final_status(status)) failures.push_back(id + ": not finished (" + status + ")");
    if (status == "failed") failures.push_back(id + ": failed: " + j["error"].dump());
    const auto events = all_events(c, id);
    if (!events) {
      failures.push_back(id + ": events unreadable");
    } else {
      events_checked += static_cast<int>(events->size());
      if (const std::string why = stream_problem(*events, true); !why.empty()) failures.push_back(id + ": stream: " + why);
    }
  }
  for (const auto& [id, seed] : acknowledged) {
    if (!listed.count(id)) {
      failures.push_back(id + ": acknowledged but missing");
      continue;
    }
    const json j = chute::e2e::get_json(c, "/v1/jobs/" + id);
    if (j["status"] == "failed" || !final_status(j["status"])) continue;
    ++finished;
    chute::e2e::wait_final(rc, ref_id[id], 600);
    auto ours = c.Get("/v1/jobs/" + id + "/profiles");
    auto theirs = rc.Get("/v1/jobs/" + ref_id[id] + "/profiles");
    if (!ours || !theirs || ours->status != 200 || theirs->status != 200) {
      failures.push_back(id + ": no result");
    } else if (physics(json::parse(ours->body)) == physics(json::parse(theirs->body))) {
      ++identical;
    } else {
      failures.push_back(id + ": result differs from the uninterrupted run");
    }
  }
  const json out{{"kills", kills},
                 {"clients", opt.clients},
                 {"seed", opt.seed},
                 {"steps_per_job", opt.steps},
                 {"soak_seconds", soak_s},
                 {"mean_restart_seconds", kills ? down_s / kills : 0.0},
                 {"submissions_attempted", submit_attempts.load()},
                 {"submissions_refused_or_unanswered", submit_errors.load()},
                 {"acknowledged", acknowledged.size()},
                 {"jobs_listed", listed.size()},
                 {"polls", polls.load()},
                 {"polls_unanswered", poll_errors.load()},
                 {"live_pages_with_gaps", live_gaps.load()},
                 {"events_checked", events_checked},
                 {"resumes", resumes},
                 {"jobs_resumed_at_least_once", interrupted_jobs},
                 {"finished_jobs", finished},
                 {"results_identical", identical},
                 {"failures", failures}};
  std::cout << out.dump(1) << "\n";
  d.stop();
  reference.stop();
  if (opt.dir.empty() && failures.empty()) fs::remove_all(dir);
  return failures.empty() && live_gaps == 0 ? 0 : 1;
}
