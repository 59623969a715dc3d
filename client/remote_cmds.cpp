#include "remote_cmds.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "chute/run/job_vocabulary.hpp"
#include "chute/run/run.hpp"
#include "exit_codes.hpp"
#include "progress_bar.hpp"
#include "remote_client.hpp"

namespace chute::cli {

namespace {

using nlohmann::json;

const char* kRemoteUsage =
    "usage: chute submit SPEC.json [--wait] [--priority N] [--quiet]   queue a job; prints its id\n"
    "       chute list [--status S] [--limit N] [--offset N] [--json]  jobs, newest first\n"
    "       chute status ID [--json]                                   one job\n"
    "       chute watch ID [--interval S]                              live progress until the job ends\n"
    "       chute profiles ID [-o FILE]                                the result JSON\n"
    "       chute cancel ID                                            stop a queued or running job\n"
    "       chute resume ID                                            continue a cancelled job\n"
    "  every command takes --server URL (default $CHUTE_SERVER or http://127.0.0.1:8080)\n"
    "  and --token-file FILE (default: the token in $CHUTE_TOKEN, if set)\n"
    "  exit codes: see chute --help\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The arguments every remote command takes, and the rest.
struct Invocation {
  std::string cmd;
  std::string server;
  std::string token;
  std::vector<std::string> positional;
  std::vector<std::pair<std::string, std::string>> options;  // flag, value ("" for switches)
  bool has(const std::string& flag) const {
    for (const auto& o : options) {
      if (o.first == flag) return true;
    }
    return false;
  }
  std::string value(const std::string& flag, const std::string& fallback = "") const {
    for (const auto& o : options) {
      if (o.first == flag) return o.second;
    }
    return fallback;
  }
};

bool read_text(const std::string& path, std::string& out) {
  std::ostringstream ss;
  if (path == "-") {
    ss << std::cin.rdbuf();
  } else {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    ss << in.rdbuf();
  }
  out = ss.str();
  return true;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// flags that take a value, per command; anything else starting with '-' is a switch
bool takes_value(const std::string& flag) {
  return flag == "--server" || flag == "--token-file" || flag == "--priority" || flag == "--status" ||
         flag == "--limit" || flag == "--offset" || flag == "--interval" || flag == "-o";
}

Invocation parse(const std::string& cmd, const std::vector<std::string>& args,
                 const std::vector<std::string>& allowed, std::size_t positional) {
  Invocation inv;
  inv.cmd = cmd;
  inv.server = default_server();
  inv.token = default_token();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.size() > 1 && a[0] == '-') {
      const bool common = a == "--server" || a == "--token-file";
      if (!common && std::find(allowed.begin(), allowed.end(), a) == allowed.end()) {
        throw UsageError("unknown option '" + a + "'");
      }
      std::string v;
      if (takes_value(a)) {
        if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
        v = args[++i];
      }
      if (a == "--server") {
        inv.server = v;
      } else if (a == "--token-file") {
        if (!read_text(v, inv.token)) throw UsageError("cannot read the token file " + v);
        inv.token = trim(inv.token.substr(0, inv.token.find('\n')));
      } else {
        inv.options.emplace_back(a, v);
      }
    } else {
      inv.positional.push_back(a);
    }
  }
  if (inv.positional.size() != positional) {
    throw UsageError(positional == 0 ? "takes no arguments besides options"
                                     : "expects " + std::to_string(positional) + " argument(s)");
  }
  return inv;
}

template <class T>
T number_option(const Invocation& inv, const std::string& flag, T fallback, T lo, T hi) {
  if (!inv.has(flag)) return fallback;
  const std::string v = inv.value(flag);
  std::istringstream in(v);
  T out{};
  if (!(in >> out) || !in.eof() || out < lo || out > hi) throw UsageError(flag + ": bad value '" + v + "'");
  return out;
}

std::string encode(const std::string& s) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::optional<json> body_json(const HttpReply& r) {
  json j = json::parse(r.body, nullptr, false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

// Reports a reply that is not a success and returns the exit code for it.
int refuse(const Invocation& inv, const HttpReply& r) {
  if (r.status == 0) {
    std::fprintf(stderr, "chute %s: cannot reach %s: %s\n", inv.cmd.c_str(), inv.server.c_str(),
                 r.transport_error.c_str());
    return kUnreachable;
  }
  std::string detail = "HTTP " + std::to_string(r.status);
  if (auto j = body_json(r); j && j->contains("error") && (*j)["error"].is_object()) {
    const json& e = (*j)["error"];
    detail = e.value("code", "error");
    if (e.contains("field") && e["field"].is_string()) detail += ": " + e["field"].get<std::string>();
    detail += ": " + e.value("message", "");
  }
  std::fprintf(stderr, "chute %s: %s\n", inv.cmd.c_str(), detail.c_str());
  switch (r.status) {
    case 400:
    case 413:
    case 415: return kBadSpec;
    case 401: return kUnauthorized;
    case 404: return kNotFound;
    case 409: return kConflict;
    default: return kUnexpected;
  }
}

bool ok(const HttpReply& r) { return r.status >= 200 && r.status < 300; }

std::string job_path(const std::string& id) { return "/v1/jobs/" + encode(id); }

double num(const json& j, const char* key, double fallback = 0) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

Progress progress_of(const json& job) {
  const json& p = job.contains("progress") && job["progress"].is_object() ? job["progress"] : json::object();
  Progress out{};
  out.phase = phase_from(job.value("phase", "done")).value_or(Phase::done);
  out.t = num(p, "t");
  out.t_target = num(p, "t_target");
  out.step = static_cast<std::uint64_t>(num(p, "step"));
  out.fraction = num(p, "fraction");
  out.steps_per_s = num(p, "steps_per_s");
  out.eta_s = num(p, "eta_s", -1);
  out.ke_per_grain = num(p, "ke_per_grain");
  out.q_star = num(p, "q_star");
  return out;
}

// a status the server names that no further event changes
bool final_status(const std::string& s) {
  const auto status = job_status_from(s);
  return status && is_final(*status);
}

int exit_for_status(const std::string& s) {
  if (s == "failed") return kJobFailed;
  if (s == "cancelled") return kJobCancelled;
  return kOk;
}

std::string describe(const json& job) {
  char buf[256];
  const json& p = job.contains("progress") ? job["progress"] : json::object();
  std::snprintf(buf, sizeof buf, "%s: %s, phase %s, %s, %.0f%%, step %.0f", job.value("id", "?").c_str(),
                job.value("status", "?").c_str(), job.value("phase", "?").c_str(),
                describe_time(progress_of(job)).c_str(), 100 * num(p, "fraction"), num(p, "step"));
  std::string out = buf;
  if (job.contains("error") && job["error"].is_string()) out += ", error: " + job["error"].get<std::string>();
  return out;
}

// A few lines about a result document: outcome, time, and any scalar results.
void print_summary(const json& r) {
  std::printf("status %s at t = %.4g after %.0f steps", r.value("status", "?").c_str(), num(r, "time"),
              num(r, "steps"));
  if (r.contains("steady_at") && r["steady_at"].is_number()) std::printf(", steady from t = %.4g", num(r, "steady_at"));
  std::printf("%s\n", r.value("provisional", false) ? " (provisional)" : "");
  if (r.contains("scene") && r["scene"].is_object()) {
    std::printf("  %.0f mobile grains on a base of %.0f\n", num(r["scene"], "n_mobile"), num(r["scene"], "n_base"));
  }
  if (r.contains("warnings") && r["warnings"].is_array()) {
    for (const auto& w : r["warnings"]) {
      if (w.is_string()) std::printf("  warning: %s\n", w.get<std::string>().c_str());
    }
  }
  if (r.contains("profiles") && r["profiles"].is_object()) {
    const json& p = r["profiles"];
    const std::size_t slabs = p.contains("z") && p["z"].is_array() ? p["z"].size() : 0;
    std::printf("  profiles: %zu fields on %zu slabs, %.0f samples\n", p.size(), slabs, num(r, "samples"));
  }
  if (r.contains("scalars") && r["scalars"].is_object()) {
    for (const auto& [name, v] : r["scalars"].items()) {
      const json& value = v.is_object() ? v.value("value", json()) : v;
      if (!value.is_number()) continue;
      std::printf("  %-22s %12.6g", name.c_str(), value.get<double>());
      if (v.is_object() && v.contains("uncertainty") && v["uncertainty"].is_number()) {
        std::printf(" +- %-10.3g", v["uncertainty"].get<double>());
      } else {
        std::printf("    %-10s", "");
      }
      if (v.is_object() && v.contains("unit") && v["unit"].is_string() && v["unit"] != "1") {
        std::printf(" %s", v["unit"].get<std::string>().c_str());
      }
      std::printf("\n");
    }
  }
}

// Splits a text/event-stream into messages (event type, id, data); comments are dropped.
class EventStreamParser {
 public:
  using Handler = std::function<void(const std::string& type, const std::string& id, const std::string& data)>;
  explicit EventStreamParser(Handler on_message) : on_message_(std::move(on_message)) {}
  void feed(const char* data, std::size_t size) {
    buffer_.append(data, size);
    std::size_t start = 0;
    for (std::size_t nl; (nl = buffer_.find('\n', start)) != std::string::npos; start = nl + 1) {
      std::string line = buffer_.substr(start, nl - start);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      take(line);
    }
    buffer_.erase(0, start);
  }

 private:
  void take(const std::string& line) {
    if (line.empty()) {
      if (!data_.empty()) on_message_(type_.empty() ? "message" : type_, id_, data_);
      type_.clear();
      id_.clear();
      data_.clear();
      return;
    }
    if (line[0] == ':') return;
    const std::size_t colon = line.find(':');
    const std::string name = line.substr(0, colon);
    std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
    if (!value.empty() && value[0] == ' ') value.erase(0, 1);
    if (name == "event") type_ = value;
    else if (name == "id") id_ = value;
    else if (name == "data") data_ += (data_.empty() ? "" : "\n") + value;
  }

  Handler on_message_;
  std::string buffer_, type_, id_, data_;
};

// Folds one streamed event into the job as GET /v1/jobs/{id} would show it, as far as the
// progress line needs: status, phase and progress. At a phase change the end of the run is
// taken from the spec's protocol until the next progress event brings the run's own figure:
// at most t + t_transient_max + t_sample from the start of the transient, t + t_sample from
// the start of sampling (numerics.max_steps may end it sooner).
void apply_event(json& job, const std::string& type, const json& d) {
  if (!d.is_object()) return;
  json& p = job["progress"];
  if (type == "submitted" || type == "resume_requested" || type == "suspended") job["status"] = "queued";
  if (type == "started" || type == "resumed") job["status"] = "running";
  if (type == "cancel_requested") job["status"] = "cancelling";
  if (d.contains("phase") && d["phase"].is_string()) job["phase"] = d["phase"];
  for (const char* key : {"step", "t"}) {
    if (d.contains(key)) p[key] = d[key];
  }
  if (type == "phase_changed") {
    const json protocol = job.contains("spec") ? job["spec"].value("protocol", json::object()) : json::object();
    const std::string phase = d.value("phase", "");
    double end = 0;
    if (phase == "transient") end = num(d, "t") + num(protocol, "t_transient_max") + num(protocol, "t_sample");
    else if (phase == "sampling") end = num(d, "t") + num(protocol, "t_sample");
    else if (phase == "done") end = num(d, "t");
    p["t_target"] = end;  // 0: not known
  }
  if (type == "progress") {
    for (const char* key : {"t_target", "fraction", "steps_per_s", "eta_s", "ke_per_grain", "q_star"}) {
      if (d.contains(key)) p[key] = d[key];
    }
  } else if (num(p, "t_target") > 0) {
    p["fraction"] = std::clamp(num(p, "t") / num(p, "t_target"), 0.0, 1.0);
  }
}

// Follows the job until it ends, drawing its progress: its live events (server-sent events)
// when the server has them, else polling every `interval`. Returns the exit code for how it ended.
int watch(const Invocation& inv, ApiClient& api, const std::string& id, double interval, bool quiet, bool summary) {
  const bool tty = !quiet && isatty(STDERR_FILENO);
  std::string last_line;
  int unreachable = 0;
  bool streaming = true;
  std::int64_t last_id = 0;      // the newest event folded into `job`
  std::int64_t shown_from = -1;  // events up to this version are history: folded, not drawn
  double known_end = 0;          // t_target as the events had it
  json job;
  const auto draw = [&] {
    const std::string status = job.value("status", "?");
    if (tty) {
      std::fprintf(stderr, "\r%s  %s\033[K", format_progress(progress_of(job)).c_str(), status.c_str());
      std::fflush(stderr);
    } else if (!quiet) {
      const std::string line = status + " " + job.value("phase", "?");
      if (line != last_line) std::fprintf(stderr, "%s\n", describe(job).c_str());
      last_line = line;
    }
  };
  for (;;) {
    const HttpReply r = api.get(job_path(id));
    if (r.status == 0 && ++unreachable <= 20) {  // the daemon may be restarting
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      continue;
    }
    if (!ok(r)) return refuse(inv, r);
    unreachable = 0;
    auto j = body_json(r);
    if (!j || !j->is_object()) {
      std::fprintf(stderr, "chute %s: the server's answer is not a job\n", inv.cmd.c_str());
      return kUnexpected;
    }
    job = *j;
    if (final_status(job.value("status", "?"))) break;
    if (shown_from < 0) shown_from = job.value("version", 0);
    if (num(job["progress"], "t_target") <= 0 && known_end > 0) job["progress"]["t_target"] = known_end;
    if (!streaming) {
      draw();
      std::this_thread::sleep_for(std::chrono::duration<double>(interval));
      continue;
    }
    // every event (the phase changes say where the run ends), then the new ones as they happen
    bool ended = false;
    EventStreamParser parser([&](const std::string& type, const std::string&, const std::string& data) {
      if (type == "end") {
        ended = true;
        return;
      }
      if (type == "live") {  // the worker's fresher progress: the job document, without its spec
        json live = json::parse(data, nullptr, false);
        if (!live.is_object()) return;
        if (job.contains("spec")) live["spec"] = job["spec"];
        job = std::move(live);
        draw();
        return;
      }
      const json e = json::parse(data, nullptr, false);
      if (!e.is_object() || !e.contains("data")) return;
      apply_event(job, type, e["data"]);
      last_id = std::max<std::int64_t>(last_id, e.value("version", std::int64_t{0}));
      known_end = num(job["progress"], "t_target");
      if (last_id >= shown_from) draw();  // from the state the job was in when watch began
    });
    const long live_ms = std::lround(std::max(interval, 0.1) * 1000);  // live progress every --interval
    const HttpReply s = api.stream(job_path(id) + "/events?stream=1&heartbeat=5&live_ms=" + std::to_string(live_ms),
                                   std::to_string(last_id), [&](const char* d, std::size_t n) {
                                     parser.feed(d, n);
                                     return !ended;
                                   });
    if (s.status == 400 || s.status == 404 || s.status == 405) streaming = false;  // a server without the stream
    else if (s.status != 0 && !ok(s)) return refuse(inv, s);
    if (!ended) std::this_thread::sleep_for(std::chrono::duration<double>(std::min(interval, 0.5)));
  }
  if (tty) std::fprintf(stderr, "\r\033[K");
  const std::string status = job.value("status", "?");
  if (!quiet) std::fprintf(stderr, "%s\n", describe(job).c_str());
  if (summary && job.contains("result") && job["result"].value("available", false)) {
    const HttpReply r = api.get(job_path(id) + "/profiles");
    if (!ok(r)) return refuse(inv, r);
    if (auto doc = body_json(r)) print_summary(*doc);
  }
  return exit_for_status(status);
}

int submit(const Invocation& inv, ApiClient& api) {
  const std::string& path = inv.positional[0];
  std::string text;
  if (!read_text(path, text)) {
    std::fprintf(stderr, "chute submit: cannot read %s: %s\n", path.c_str(), std::strerror(errno));
    return kIo;
  }
  if (inv.has("--priority")) {
    const int priority = number_option<int>(inv, "--priority", 0, -1000000, 1000000);
    json spec = json::parse(text, nullptr, false);
    if (!spec.is_object()) {
      std::fprintf(stderr, "chute submit: %s is not a JSON object\n", path.c_str());
      return kBadSpec;
    }
    spec["priority"] = priority;
    text = spec.dump();
  }
  const HttpReply r = api.post("/v1/jobs", text, "application/json");
  if (!ok(r)) return refuse(inv, r);
  const auto j = body_json(r);
  if (!j || !j->contains("id")) {
    std::fprintf(stderr, "chute submit: the server's answer has no job id\n");
    return kUnexpected;
  }
  const std::string id = (*j)["id"].get<std::string>();
  if (r.status == 201) std::fprintf(stderr, "chute: submitted job %s\n", id.c_str());
  else std::fprintf(stderr, "chute: job %s has the same spec and seed (%s)\n", id.c_str(), j->value("status", "?").c_str());
  std::printf("%s\n", id.c_str());
  std::fflush(stdout);
  if (!inv.has("--wait")) return kOk;
  return watch(inv, api, id, 0.5, inv.has("--quiet"), true);
}

int list(const Invocation& inv, ApiClient& api) {
  std::string query = "?limit=" + std::to_string(number_option<int>(inv, "--limit", 50, 1, 1000)) +
                      "&offset=" + std::to_string(number_option<long>(inv, "--offset", 0, 0, 1L << 40));
  if (inv.has("--status")) query += "&status=" + encode(inv.value("--status"));
  const HttpReply r = api.get("/v1/jobs" + query);
  if (!ok(r)) return refuse(inv, r);
  if (inv.has("--json")) {
    std::printf("%s\n", r.body.c_str());
    return kOk;
  }
  const auto j = body_json(r);
  if (!j || !j->contains("jobs")) return kUnexpected;
  std::printf("%-16s  %-10s  %-9s  %6s  %4s  %-20s  %s\n", "ID", "STATUS", "PHASE", "DONE", "PRIO", "NAME",
              "SUBMITTED");
  for (const json& job : (*j)["jobs"]) {
    const json& p = job["progress"];
    std::printf("%-16s  %-10s  %-9s  %5.1f%%  %4d  %-20s  %s\n", job.value("id", "").c_str(),
                job.value("status", "").c_str(), job.value("phase", "").c_str(), 100 * num(p, "fraction"),
                job.value("priority", 0), job["name"].is_string() ? job["name"].get<std::string>().c_str() : "",
                job["timestamps"]["submitted"].is_string() ? job["timestamps"]["submitted"].get<std::string>().c_str()
                                                           : "");
  }
  const auto total = (*j).value("total", 0);
  const auto shown = (*j)["jobs"].size();
  if (static_cast<std::size_t>(total) > shown) {
    std::printf("(%zu of %d; --offset and --limit show more)\n", shown, total);
  }
  return kOk;
}

int status(const Invocation& inv, ApiClient& api) {
  const HttpReply r = api.get(job_path(inv.positional[0]));
  if (!ok(r)) return refuse(inv, r);
  if (inv.has("--json")) {
    std::printf("%s\n", r.body.c_str());
    return kOk;
  }
  const auto j = body_json(r);
  if (!j) return kUnexpected;
  const json& p = (*j)["progress"];
  std::printf("%s\n", describe(*j).c_str());
  std::printf("  %.3g steps/s, ETA %s, KE per grain %.4g, Q* %.4g\n", num(p, "steps_per_s"),
              p["eta_s"].is_number() ? (std::to_string(static_cast<long>(num(p, "eta_s"))) + " s").c_str() : "--",
              num(p, "ke_per_grain"), num(p, "q_star"));
  std::printf("  starts %d, resumes %d, checkpoints %zu, result %s\n", j->value("starts", 0), j->value("resumes", 0),
              (*j)["checkpoints"].size(),
              (*j)["result"].value("available", false)
                  ? ((*j)["result"].value("provisional", false) ? "provisional" : "final")
                  : "none");
  return kOk;
}

int profiles(const Invocation& inv, ApiClient& api) {
  const HttpReply r = api.get(job_path(inv.positional[0]) + "/profiles");
  if (!ok(r)) return refuse(inv, r);
  if (r.header("X-Chute-Provisional") == "true") {
    std::fprintf(stderr, "chute profiles: provisional (the job has not finished)\n");
  }
  if (!inv.has("-o")) {
    std::printf("%s\n", r.body.c_str());
    return kOk;
  }
  const std::string out_path = inv.value("-o");
  std::ofstream out(out_path, std::ios::binary);
  out << r.body << "\n";
  out.close();
  if (!out) {
    std::fprintf(stderr, "chute profiles: cannot write %s\n", out_path.c_str());
    return kIo;
  }
  return kOk;
}

int transition(const Invocation& inv, ApiClient& api, const char* action) {
  const HttpReply r = api.post(job_path(inv.positional[0]) + "/" + action, "", "application/json");
  if (!ok(r)) return refuse(inv, r);
  const auto j = body_json(r);
  if (!j) return kUnexpected;
  std::printf("%s\n", describe(*j).c_str());
  return kOk;
}

}  // namespace

const char* remote_usage() { return kRemoteUsage; }

bool is_remote_command(const std::string& cmd, const std::vector<std::string>& args) {
  if (cmd == "submit" || cmd == "list" || cmd == "status" || cmd == "watch" || cmd == "cancel") return true;
  if (cmd != "resume" && cmd != "profiles") return false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--server") return true;
    if (takes_value(args[i])) {
      ++i;
      continue;
    }
    if (args[i].empty() || args[i][0] == '-') continue;
    const std::string& a = args[i];
    std::error_code ec;
    return valid_job_id(a) && !std::filesystem::exists(a, ec);
  }
  return false;
}

int cmd_remote(const std::string& cmd, const std::vector<std::string>& args) {
  Invocation inv;
  try {
    if (cmd == "submit") inv = parse(cmd, args, {"--wait", "--priority", "--quiet"}, 1);
    else if (cmd == "list") inv = parse(cmd, args, {"--status", "--limit", "--offset", "--json"}, 0);
    else if (cmd == "status") inv = parse(cmd, args, {"--json"}, 1);
    else if (cmd == "watch") inv = parse(cmd, args, {"--interval", "--quiet"}, 1);
    else if (cmd == "profiles") inv = parse(cmd, args, {"-o"}, 1);
    else if (cmd == "cancel" || cmd == "resume") inv = parse(cmd, args, {}, 1);
    else throw UsageError("unknown command");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "chute %s: %s\n%s", cmd.c_str(), e.what(), kRemoteUsage);
    return kUsage;
  }
  ApiClient api(inv.server, inv.token);
  if (!api.valid()) {
    std::fprintf(stderr, "chute %s: cannot use the server URL '%s'\n", cmd.c_str(), inv.server.c_str());
    return kUsage;
  }
  try {
    if (cmd == "submit") return submit(inv, api);
    if (cmd == "list") return list(inv, api);
    if (cmd == "status") return status(inv, api);
    if (cmd == "watch") {
      return watch(inv, api, inv.positional[0], number_option<double>(inv, "--interval", 0.5, 0.05, 60.0),
                   inv.has("--quiet"), false);
    }
    if (cmd == "profiles") return profiles(inv, api);
    return transition(inv, api, cmd.c_str());
  } catch (const UsageError& e) {
    std::fprintf(stderr, "chute %s: %s\n%s", cmd.c_str(), e.what(), kRemoteUsage);
    return kUsage;
  } catch (const json::exception& e) {
    std::fprintf(stderr, "chute %s: unexpected answer from the server: %s\n", cmd.c_str(), e.what());
    return kUnexpected;
  }
}

}  // namespace chute::cli
