#include "campaign_cmds.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "chute/analysis/campaign.hpp"
#include "chute/analysis/campaign_report.hpp"
#include "remote_client.hpp"

namespace chute::cli {

using nlohmann::json;

namespace {

constexpr int kOk = 0, kUnexpected = 1, kUsage = 2, kRefused = 3, kIo = 4, kUnreachable = 5, kNotFound = 6,
              kState = 7, kCancelled = 9, kAuth = 10;

const char* kCampaignUsage =
    "usage: chute campaign submit FILE [--wait]\n"
    "       chute campaign status ID\n"
    "       chute campaign table ID [--csv]\n"
    "       chute campaign fits ID\n"
    "       chute campaign report ID -o DIR        (through the server)\n"
    "       chute campaign report --table TABLE.json -o DIR   (offline, from a report's table.json)\n"
    "       chute campaign rerun ID [--where PATH=VALUE]... [--member JOB]... [--set PATH=VALUE]... [--priority N]\n"
    "                             re-run chosen members at other numerics; --set defaults to\n"
    "                             numerics.model=explicit, the paper's numerics for an auto campaign\n"
    "       chute campaign cancel|resume ID\n"
    "  every command takes --server URL (default $CHUTE_SERVER or http://127.0.0.1:8080)\n"
    "  and --token-file FILE (default: the token in $CHUTE_TOKEN, if set)\n";

struct Call {
  std::string sub;
  std::vector<std::string> positional;
  std::string server, token, out_dir, table_file;
  std::vector<std::string> where, members, set;  // PATH=VALUE, job ids, PATH=VALUE
  std::string priority;
  bool wait = false, csv = false;
};

// PATH=VALUE into {path: value}; the value as JSON when it parses, else as a string.
bool parse_assignments(const std::vector<std::string>& items, const char* option, json& out) {
  for (const std::string& a : items) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "chute campaign rerun: %s wants PATH=VALUE, got '%s'\n", option, a.c_str());
      return false;
    }
    const std::string text = a.substr(eq + 1);
    json v = json::parse(text, nullptr, false);
    out[a.substr(0, eq)] = v.is_discarded() ? json(text) : v;
  }
  return true;
}

std::string fmt(const json& v, int prec = 4) { return analysis::format_number(v, prec); }

// The answer as JSON, or the exit code of the failure (printed).
int check(const HttpReply& r, const std::string& what, json* out) {
  if (r.status == 0) {
    std::fprintf(stderr, "chute campaign %s: cannot reach the server: %s\n", what.c_str(), r.transport_error.c_str());
    return kUnreachable;
  }
  if (r.status >= 200 && r.status < 300) {
    if (!out) return kOk;
    try {
      *out = json::parse(r.body);
      return kOk;
    } catch (const json::parse_error&) {
      std::fprintf(stderr, "chute campaign %s: the server's answer is not JSON\n", what.c_str());
      return kUnexpected;
    }
  }
  std::string message = r.body;
  try {
    const json e = json::parse(r.body).at("error");
    message = e.value("message", "");
    if (e.contains("field") && e["field"].is_string()) message = e["field"].get<std::string>() + ": " + message;
  } catch (const std::exception&) {
  }
  std::fprintf(stderr, "chute campaign %s: %s\n", what.c_str(), message.c_str());
  switch (r.status) {
    case 400: return kRefused;
    case 401: return kAuth;
    case 404: return kNotFound;
    case 409: return kState;
    default: return kUnexpected;
  }
}

bool write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  return static_cast<bool>(out);
}

void print_status(const json& v) {
  std::printf("campaign %s (%s): %s\n", v.value("id", "").c_str(), v.value("name", "").c_str(),
              v.value("state", "").c_str());
  std::printf("members %d (grid %d, adaptive %d, re-runs %d), finished %d, progress %.0f%%, eta %s s\n",
              v.value("members", 0), v.value("grid_members", 0), v.value("adaptive_members", 0), v.value("reruns", 0),
              v.value("finished", 0),
              100 * v.value("progress", 0.0), fmt(v.value("eta_s", json(nullptr)), 3).c_str());
  const json by_status = v.value("members_by_status", json::object());
  for (const auto& [status, jobs] : by_status.items()) {
    std::printf("  %-11s %zu\n", status.c_str(), jobs.size());
  }
  const json e = v.value("estimate", json(nullptr));
  if (e.is_object()) {
    std::printf("estimated CPU time at most %s s in all (%s s with numerics.model auto), at %s particle-steps/s per "
                "thread (%s)\n",
                fmt(e["cpu_s_total"], 3).c_str(), fmt(e.value("auto", e["cpu_s_total"]), 3).c_str(),
                fmt(e["particle_steps_per_s_per_thread"], 3).c_str(), e.value("rate_source", "").c_str());
  }
}

void print_fits(const json& f) {
  for (const json& x : f["fits"]) {
    std::printf("%s: %s\n", x["name"].get<std::string>().c_str(),
                x["ok"].get<bool>() ? x["law"].get<std::string>().c_str()
                                    : ("not fitted: " + x.value("reason", std::string())).c_str());
    if (!x["ok"].get<bool>()) continue;
    for (const json& c : x["coefficients"]) {
      std::printf("  %-22s %10s +- %-10s paper %s\n", c["name"].get<std::string>().c_str(), fmt(c["value"]).c_str(),
                  fmt(c["uncertainty"], 2).c_str(), fmt(c["paper"]).c_str());
    }
    std::printf("  members used %zu, excluded %zu, chi2/dof %s/%d\n", x["used"].size(), x["excluded"].size(),
                fmt(x["chi2"], 3).c_str(), x["dof"].get<int>());
  }
}

// table.json, table.csv, fits.json, report.md and every figure into `dir`.
int write_report(const json& table, const json& fits, const std::string& out_dir) {
  std::error_code ec;
  const std::filesystem::path dir(out_dir);
  std::filesystem::create_directories(dir, ec);
  bool ok = !ec && write_file(dir / "table.json", table.dump(1)) &&
            write_file(dir / "table.csv", analysis::table_csv(table)) && write_file(dir / "fits.json", fits.dump(1)) &&
            write_file(dir / "report.md", analysis::report_markdown(table, fits));
  for (const std::string& f : analysis::figure_names()) {
    ok = ok && write_file(dir / (f + ".svg"), *analysis::figure_svg(table, fits, f));
  }
  if (!ok) {
    std::fprintf(stderr, "chute campaign report: cannot write into %s\n", out_dir.c_str());
    return kIo;
  }
  std::printf("%s\n", (dir / "report.md").string().c_str());
  return kOk;
}

// The JSON document in `path` into `out`, or the exit code of the failure (printed as `what`'s).
int read_json_file(const std::string& path, const char* what, json& out) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "chute campaign %s: cannot read %s\n", what, path.c_str());
    return kIo;
  }
  std::stringstream text;
  text << in.rdbuf();
  try {
    out = json::parse(text.str());
  } catch (const json::parse_error& e) {
    std::fprintf(stderr, "chute campaign %s: %s is not JSON: %s\n", what, path.c_str(), e.what());
    return kRefused;
  }
  return kOk;
}

// report --table: the same pages from a table.json alone, no server.
int offline_report(const Call& c) {
  json table;
  if (int rc = read_json_file(c.table_file, "report", table)) return rc;
  if (!table.is_object() || !table.contains("rows") || !table["rows"].is_array()) {
    std::fprintf(stderr, "chute campaign report: %s is not a campaign table (no rows)\n", c.table_file.c_str());
    return kRefused;
  }
  try {
    return write_report(table, analysis::fits_document(table, table.value("state", "") == "completed"), c.out_dir);
  } catch (const json::exception& e) {
    std::fprintf(stderr, "chute campaign report: %s is not a campaign table: %s\n", c.table_file.c_str(), e.what());
    return kRefused;
  }
}

int run(const Call& c, ApiClient& api) {
  const auto id = [&]() { return c.positional.at(0); };
  json j;
  if (c.sub == "submit") {
    json doc;
    if (int rc = read_json_file(c.positional.at(0), "submit", doc)) return rc;
    try {
      campaign::parse_campaign(doc);  // refuse a bad axis here, naming it, before the server does
    } catch (const SpecError& e) {
      std::fprintf(stderr, "chute campaign submit: invalid campaign: %s\n", e.what());
      return kRefused;
    }
    const HttpReply r = api.post("/v1/campaigns", doc.dump(), "application/json");
    if (int rc = check(r, "submit", &j)) return rc;
    std::printf("%s\n", j.value("id", "").c_str());
    std::fprintf(stderr, "%s campaign %s: %d members\n", r.status == 201 ? "submitted" : "already submitted:",
                 j.value("id", "").c_str(), j.value("members", 0));
    const json e = j.value("estimate", json(nullptr));
    if (e.is_object()) {
      std::fprintf(stderr, "estimated CPU time at most %s s (%s s with numerics.model auto)\n",
                   fmt(e["cpu_s_total"], 3).c_str(), fmt(e.value("auto", e["cpu_s_total"]), 3).c_str());
    }
    if (!c.wait) return kOk;
    const std::string cid = j["id"];
    while (true) {
      if (int rc = check(api.get("/v1/campaigns/" + cid), "submit", &j)) return rc;
      if (j["state"] == "completed") break;
      if (j["state"] == "cancelled") {
        std::fprintf(stderr, "chute campaign submit: campaign %s was cancelled\n", cid.c_str());
        return kCancelled;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    print_status(j);
    return kOk;
  }
  if (c.sub == "status") {
    if (int rc = check(api.get("/v1/campaigns/" + id()), "status", &j)) return rc;
    print_status(j);
    return kOk;
  }
  if (c.sub == "table") {
    const HttpReply r = api.get("/v1/campaigns/" + id() + "/table" + (c.csv ? "?format=csv" : ""));
    if (c.csv) {
      if (int rc = check(r, "table", nullptr)) return rc;
      std::fputs(r.body.c_str(), stdout);
      return kOk;
    }
    if (int rc = check(r, "table", &j)) return rc;
    std::printf("%-16s %-10s %-12s", "job", "status", "phase");
    for (const json& a : j["axes"]) std::printf(" %14s", a.get<std::string>().c_str());
    std::printf(" %18s %18s %18s\n", "Q_star", "l", "h");
    for (const json& row : j["rows"]) {
      std::printf("%-16s %-10s %-12s", row["job"].get<std::string>().c_str(), row["status"].get<std::string>().c_str(),
                  row["phase"].is_string() ? row["phase"].get<std::string>().c_str() : "-");
      for (const json& a : j["axes"]) std::printf(" %14s", row["axes"][a.get<std::string>()].dump().c_str());
      for (const char* n : {"Q_star", "l", "h"}) {
        const json s = row["scalars"].value(n, json::object());
        std::printf(" %18s", (fmt(s.value("value", json(nullptr))) + " +- " +
                              fmt(s.value("uncertainty", json(nullptr)), 2)).c_str());
      }
      std::printf("\n");
    }
    return kOk;
  }
  if (c.sub == "fits") {
    if (int rc = check(api.get("/v1/campaigns/" + id() + "/fits"), "fits", &j)) return rc;
    print_fits(j);
    return kOk;
  }
  if (c.sub == "cancel" || c.sub == "resume") {
    if (int rc = check(api.post("/v1/campaigns/" + id() + "/" + c.sub, "", "application/json"), c.sub, &j)) return rc;
    print_status(j);
    return kOk;
  }
  if (c.sub == "report") {
    json table, fits;
    if (int rc = check(api.get("/v1/campaigns/" + id() + "/table"), "report", &table)) return rc;
    if (int rc = check(api.get("/v1/campaigns/" + id() + "/fits"), "report", &fits)) return rc;
    return write_report(table, fits, c.out_dir);
  }
  if (c.sub == "rerun") {
    json body = json::object(), where = json::object(), set = json::object();
    if (!parse_assignments(c.where, "--where", where) || !parse_assignments(c.set, "--set", set)) return kUsage;
    if (!where.empty()) body["where"] = where;
    if (!c.members.empty()) body["members"] = c.members;
    if (!set.empty()) body["set"] = set;
    if (!c.priority.empty()) {
      const json p = json::parse(c.priority, nullptr, false);
      if (!p.is_number_integer()) {
        std::fprintf(stderr, "chute campaign rerun: --priority wants an integer, got '%s'\n", c.priority.c_str());
        return kUsage;
      }
      body["priority"] = p;
    }
    if (int rc = check(api.post("/v1/campaigns/" + id() + "/rerun", body.dump(), "application/json"), "rerun", &j)) {
      return rc;
    }
    for (const json& r : j["reruns"]) {
      std::printf("%s\n", r.value("job", "").c_str());
      std::fprintf(stderr, "%s %s, a re-run of %s\n", r.value("created", false) ? "submitted" : "already there:",
                   r.value("job", "").c_str(), r.value("rerun_of", "").c_str());
    }
    const json e = j.value("estimate", json(nullptr));
    if (e.is_object()) std::fprintf(stderr, "estimated CPU time at most %s s\n", fmt(e["cpu_s_total"], 3).c_str());
    return kOk;
  }
  std::fprintf(stderr, "chute campaign: unknown command '%s'\n%s", c.sub.c_str(), kCampaignUsage);
  return kUsage;
}

}  // namespace

int cmd_campaign(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "-h" || args[0] == "--help") {
    std::fprintf(args.empty() ? stderr : stdout, "%s", kCampaignUsage);
    return args.empty() ? kUsage : kOk;
  }
  Call c;
  c.sub = args[0];
  c.server = default_server();
  c.token = default_token();
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool takes = a == "--server" || a == "--token-file" || a == "-o" || a == "--table" || a == "--where" ||
                       a == "--member" || a == "--set" || a == "--priority";
    if (takes && i + 1 >= args.size()) {
      std::fprintf(stderr, "chute campaign: %s needs a value\n%s", a.c_str(), kCampaignUsage);
      return kUsage;
    }
    if (a == "--server") c.server = args[++i];
    else if (a == "-o") c.out_dir = args[++i];
    else if (a == "--table") c.table_file = args[++i];
    else if (a == "--where") c.where.push_back(args[++i]);
    else if (a == "--member") c.members.push_back(args[++i]);
    else if (a == "--set") c.set.push_back(args[++i]);
    else if (a == "--priority") c.priority = args[++i];
    else if (a == "--token-file") {
      std::ifstream in(args[++i]);
      if (!in || !std::getline(in, c.token)) {
        std::fprintf(stderr, "chute campaign: cannot read the token file %s\n", args[i].c_str());
        return kUsage;
      }
    } else if (a == "--wait") c.wait = true;
    else if (a == "--csv") c.csv = true;
    else if (!a.empty() && a[0] != '-') c.positional.push_back(a);
    else {
      std::fprintf(stderr, "chute campaign: unexpected argument '%s'\n%s", a.c_str(), kCampaignUsage);
      return kUsage;
    }
  }
  if (c.sub == "report" && !c.table_file.empty()) {
    if (!c.positional.empty() || c.out_dir.empty()) {
      std::fprintf(stderr, "%s", kCampaignUsage);
      return kUsage;
    }
    return offline_report(c);
  }
  if (c.positional.size() != 1 || (c.sub == "report" && c.out_dir.empty())) {
    std::fprintf(stderr, "%s", kCampaignUsage);
    return kUsage;
  }
  ApiClient api(c.server, c.token);
  if (!api.valid()) {
    std::fprintf(stderr, "chute campaign: cannot use the server URL '%s'\n", c.server.c_str());
    return kUsage;
  }
  return run(c, api);
}

}  // namespace chute::cli
