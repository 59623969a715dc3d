// Campaigns through the real daemon: a campaign of tiny members runs to its fits and
// figures across a SIGKILL, a resubmission and a shared member create nothing, bad axes are
// refused before anything exists, cancel and resume act on every member; and the chute
// campaign commands against it.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>

#include "e2e/daemon.hpp"
#include "chute/analysis/campaign_report.hpp"
#include "server/campaigns.hpp"
#include "server/events.hpp"
#include "server/sqlite_store.hpp"

using namespace chute::e2e;
using nlohmann::json;

namespace {

// Events of `type` (any when empty) in the daemon's store, of `stream` (any when empty).
std::size_t stored(const std::filesystem::path& data, const std::string& stream, const std::string& type) {
  const auto log = chute::server::SqliteEventStore(data / "events.sqlite", chute::server::Durability::normal).read_all();
  return static_cast<std::size_t>(std::count_if(log.begin(), log.end(), [&](const chute::server::Event& e) {
    return (stream.empty() || e.stream == stream) && (type.empty() || e.type == type);
  }));
}

// Tiny members: 150 grains, steady after t = 2, ending at t = 3.
json campaign_doc(const std::string& name, json axes, json bisect = nullptr) {
  json d = {{"name", name}, {"base", json::parse(chute::e2e::steady_spec(1))}, {"axes", axes}};
  if (!bisect.is_null()) d["bisect"] = bisect;
  return d;
}

json wait_campaign(httplib::Client& c, const std::string& id, const std::string& state, double timeout_s = 240) {
  json v;
  chute::e2e::wait_for([&] {
    v = get_json(c, "/v1/campaigns/" + id);
    return v["state"] == state;
  }, timeout_s);
  return v;
}

}  // namespace

// After the restart: the campaign completes, and its table, fits, figures and events hold.
void check_after_restart(httplib::Client& c, Daemon& d, const std::string& id, const json& doc) {
  const json done = wait_campaign(c, id, "completed");
  ASSERT_EQ(done["state"], "completed") << done.dump() << d.log();
  EXPECT_EQ(done["members"], 7);
  EXPECT_EQ(done["adaptive_members"], 1);
  EXPECT_EQ(done["finished"], 7);
  EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);
  EXPECT_TRUE(done["eta_s"].is_number());

  // the table: one row per member with its axes, status and scalars
  const json table = get_json(c, "/v1/campaigns/" + id + "/table");
  ASSERT_EQ(table["rows"].size(), 7u);
  int adaptive = 0;
  for (const json& row : table["rows"]) {
    EXPECT_TRUE(row["axes"]["protocol.theta"].is_number());
    EXPECT_TRUE(row["axes"]["seed"].is_number());
    EXPECT_NE(row["status"], "queued");
    EXPECT_TRUE(row["phase"].is_string());
    if (row["adaptive"].get<bool>()) {
      ++adaptive;
      EXPECT_DOUBLE_EQ(row["axes"]["protocol.theta"].get<double>(), 44.0);
      EXPECT_EQ(row["axes"]["seed"], 1);
      // queued ahead of the rest of the grid (priority -1), not above single jobs
      EXPECT_EQ(get_json(c, "/v1/jobs/" + row["job"].get<std::string>())["priority"], 0);
    }
    if (row["status"] == "completed") {
      EXPECT_TRUE(row["scalars"]["Q_star"]["value"].is_number()) << row.dump();
    }
  }
  EXPECT_EQ(adaptive, 1);
  auto csv = c.Get("/v1/campaigns/" + id + "/table?format=csv");
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type"), "text/csv");
  EXPECT_EQ(std::count(csv->body.begin(), csv->body.end(), '\n'), 8);
  EXPECT_EQ(csv->body.rfind("job,status,phase,protocol.theta,seed,", 0), 0u) << csv->body.substr(0, 200);
  EXPECT_NE(csv->body.find("Q_star_uncertainty"), std::string::npos);

  // the fits: every fit present, fitted or with its reason, excluded members with theirs
  const json fits = get_json(c, "/v1/campaigns/" + id + "/fits");
  std::map<std::string, json> by_name;
  for (const json& f : fits["fits"]) by_name[f["name"]] = f;
  for (const char* n : {"l_over_W_vs_tan_theta", "tan_theta_vs_h_over_W", "Q_star_quadratic", "theta_1_of_W",
                        "Q_star_power_law_regime_II"}) {
    ASSERT_TRUE(by_name.count(n)) << n;
    const json& f = by_name[n];
    EXPECT_TRUE(f["ok"].get<bool>() || !f["reason"].get<std::string>().empty()) << f.dump();
    EXPECT_FALSE(f["coefficients"].empty()) << n;
  }
  EXPECT_EQ(by_name["l_over_W_vs_tan_theta"]["coefficients"][0]["paper"], 0.32);
  for (const char* fig : {"phase_diagram", "l_over_W", "h_over_W", "q_star_collapse", "theta_1", "q_star_vs_h_over_W"}) {
    auto s = c.Get("/v1/campaigns/" + id + "/figures/" + fig + ".svg");
    ASSERT_TRUE(s);
    EXPECT_EQ(s->status, 200) << fig;
    EXPECT_EQ(s->get_header_value("Content-Type"), "image/svg+xml");
    EXPECT_EQ(s->body.rfind("<svg", 0), 0u) << fig;
    EXPECT_NE(s->body.find("</svg>"), std::string::npos) << fig;
  }
  EXPECT_EQ(c.Get("/v1/campaigns/" + id + "/figures/nothing.svg")->status, 404);

  // the campaign's events: each once, across the crash
  const std::filesystem::path data = d.data_dir();
  const std::string stream = chute::server::CampaignService::stream_of(id);
  EXPECT_EQ(stored(data, stream, "campaign_created"), 1u);
  EXPECT_EQ(stored(data, stream, "member_added"), 7u);
  EXPECT_EQ(stored(data, stream, "member_finished"), 7u);
  EXPECT_EQ(stored(data, stream, "fit_published"), 1u);
  EXPECT_EQ(stored(data, stream, "campaign_completed"), 1u);
  EXPECT_EQ(stored(data, "", "submitted"), 7u);

  // resubmitted: the same campaign, nothing new
  const std::size_t before = stored(data, "", "");
  auto r = c.Post("/v1/campaigns", doc.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(r->body)["id"], id);
  // a second campaign sharing a member: the member is the same job, run once
  const json other = post_json(c, "/v1/campaigns",
                               campaign_doc("other", {{"protocol.theta", {55}}, {"seed", {1}}}).dump(), 201);
  EXPECT_NE(other["id"], id);
  const json other_done = wait_campaign(c, other["id"], "completed", 30);
  EXPECT_EQ(other_done["state"], "completed");
  // bad axes: refused naming the axis, nothing stored
  r = c.Post("/v1/campaigns", campaign_doc("bad", {{"geometry.Width", {5}}}).dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(json::parse(r->body)["error"]["field"], "axes.geometry.Width");
  r = c.Post("/v1/campaigns", campaign_doc("bad", {{"protocol.theta", {45, 120}}}).dump(), "application/json");
  EXPECT_EQ(json::parse(r->body)["error"]["field"], "axes.protocol.theta");
  EXPECT_EQ(stored(data, "", "submitted"), 7u);  // the shared member was not submitted again
  const std::string other_stream = chute::server::CampaignService::stream_of(other["id"]);
  EXPECT_EQ(stored(data, other_stream, "member_added"), 1u);
  // everything stored since the resubmission is the second campaign's own stream
  EXPECT_EQ(stored(data, "", "") - before, stored(data, other_stream, ""));
  EXPECT_EQ(get_json(c, "/v1/campaigns")["campaigns"].size(), 2u);
  EXPECT_EQ(c.Get("/v1/campaigns/0123456789abcdef")->status, 404);
}

TEST(CampaignDaemon, RunsMembersAcrossASigkillToFitsFiguresAndCreatesNothingTwice) {
  TempDaemon d;
  auto c = d.client();
  // theta 45 and 55, three seeds; the bisection adds the bottom of its range (44) for seed 1
  const json doc = campaign_doc("e2e", {{"protocol.theta", {45, 55}}, {"seed", {1, 2, 3}}},
                                {{"from", 44}, {"to", 56}, {"tolerance", 5}, {"max_members", 4}});
  auto r = c.Post("/v1/campaigns", doc.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json created = json::parse(r->body);
  const std::string id = created["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/v1/campaigns/" + id);
  EXPECT_EQ(created["grid_members"], 6);
  EXPECT_GT(created["estimate"]["cpu_s_total"].get<double>(), 0.0);
  EXPECT_EQ(created["estimate"]["cpu_s_per_member"].size(), 6u);

  // SIGKILL once some member has ended and the campaign has not
  ASSERT_TRUE(chute::e2e::wait_for([&] {
    const json v = get_json(c, "/v1/campaigns/" + id);
    return v["finished"].get<int>() >= 1 && v["state"] == "running";
  }, 120)) << d.log();
  d.kill9();
  d.start();
  auto c2 = d.client();
  check_after_restart(c2, d, id, doc);
}

TEST(CampaignDaemon, CancelAndResumeActOnEveryMember) {
  TempDaemon d;
  auto c = d.client();
  json doc = {{"name", "endless"}, {"base", json::parse(chute::e2e::endless_spec(1))}, {"axes", {{"seed", {1, 2}}}}};
  const json created = post_json(c, "/v1/campaigns", doc.dump(), 201);
  const std::string id = created["id"];
  ASSERT_TRUE(chute::e2e::wait_for([&] { return get_json(c, "/v1/campaigns/" + id)["members_by_status"].contains("running"); }, 30));
  json v = post_json(c, "/v1/campaigns/" + id + "/cancel", "", 202);
  EXPECT_EQ(v["state"], "cancelled");
  ASSERT_TRUE(chute::e2e::wait_for([&] {
    const json m = get_json(c, "/v1/campaigns/" + id)["members_by_status"];
    return m.contains("cancelled") && m["cancelled"].size() == 2;
  }, 30)) << get_json(c, "/v1/campaigns/" + id).dump();
  v = post_json(c, "/v1/campaigns/" + id + "/resume", "", 202);
  EXPECT_EQ(v["state"], "running");
  EXPECT_FALSE(v["members_by_status"].contains("cancelled")) << v.dump();
  post_json(c, "/v1/campaigns/" + id + "/cancel", "", 202);
  const std::filesystem::path data = d.data_dir();
  const std::string stream = chute::server::CampaignService::stream_of(id);
  EXPECT_EQ(stored(data, stream, "campaign_cancelled"), 2u);
  EXPECT_EQ(stored(data, stream, "campaign_resumed"), 1u);
  EXPECT_GE(stored(data, "", "resume_requested"), 2u);
}

TEST(CampaignDaemon, ReRunsChosenMembersAtOtherNumericsAndComparesThemOutsideTheFits) {
  TempDaemon d;
  auto c = d.client();
  const json created =
      post_json(c, "/v1/campaigns", campaign_doc("rerun", {{"protocol.theta", {45, 55}}, {"seed", {1}}}).dump(), 201);
  const std::string id = created["id"];
  ASSERT_EQ(wait_campaign(c, id, "completed")["state"], "completed") << d.log();
  const std::string base = "/v1/campaigns/" + id;
  const json set = {{"material.kn", 1.5e4}, {"numerics.max_steps", 20000}};
  const json body = {{"where", {{"protocol.theta", 45}}}, {"set", set}};
  const json r = post_json(c, base + "/rerun", body.dump(), 201);
  ASSERT_EQ(r["reruns"].size(), 1u) << r.dump();
  EXPECT_TRUE(r["reruns"][0]["created"].get<bool>());
  EXPECT_GT(r["estimate"]["cpu_s_total"].get<double>(), 0.0);
  const std::string rerun = r["reruns"][0]["job"], of = r["reruns"][0]["rerun_of"];
  EXPECT_EQ(r["campaign"]["state"], "running");  // a completed campaign reopens for its re-run
  const json done = wait_campaign(c, id, "completed");
  ASSERT_EQ(done["state"], "completed") << done.dump() << d.log();
  EXPECT_EQ(done["members"], 3);
  EXPECT_EQ(done["reruns"], 1);
  EXPECT_EQ(done["grid_members"], 2);

  // the table marks the re-run; the fits leave it out and compare it with its member
  const json table = get_json(c, base + "/table");
  int reruns = 0;
  for (const json& row : table["rows"]) {
    if (row["job"] == rerun) {
      ++reruns;
      EXPECT_EQ(row["rerun_of"], of);
      EXPECT_EQ(row["set"], set);
      EXPECT_DOUBLE_EQ(row["theta"].get<double>(), 45.0);
    } else {
      EXPECT_TRUE(row["rerun_of"].is_null());
    }
  }
  EXPECT_EQ(reruns, 1);
  const json fits = get_json(c, base + "/fits");
  for (const json& f : fits["fits"]) {
    EXPECT_EQ(std::count(f["used"].begin(), f["used"].end(), json(rerun)), 0) << f["name"];
  }
  ASSERT_EQ(fits["reruns"].size(), 1u);
  const json& cmp = fits["reruns"][0];
  EXPECT_EQ(cmp["rerun_of"], of);
  EXPECT_EQ(cmp["status"], "completed");
  ASSERT_TRUE(cmp["scalars"].contains("Q_star")) << cmp.dump();
  EXPECT_TRUE(cmp["scalars"]["Q_star"]["original"].is_number());
  EXPECT_TRUE(cmp["scalars"]["Q_star"]["rerun"].is_number());
  // the re-run is its own job with the new stiffness
  const json job = get_json(c, "/v1/jobs/" + rerun);
  EXPECT_DOUBLE_EQ(job["spec"]["material"]["kn"].get<double>(), 1.5e4) << job.dump();

  // the same request again: nothing new
  const std::filesystem::path data = d.data_dir();
  const std::string stream = chute::server::CampaignService::stream_of(id);
  const std::size_t added = stored(data, stream, "member_added");
  const json again = post_json(c, base + "/rerun", body.dump(), 201);
  EXPECT_FALSE(again["reruns"][0]["created"].get<bool>());
  EXPECT_EQ(stored(data, stream, "member_added"), added);
  // refusals name the field, and store nothing
  const auto refused = [&](const json& b, const std::string& field) {
    auto res = c.Post(base + "/rerun", b.dump(), "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << b.dump() << " " << res->body;
    EXPECT_EQ(json::parse(res->body)["error"]["field"], field) << res->body;
  };
  refused({{"where", {{"protocol.theta", 47}}}}, "where");
  refused({{"where", {{"protocol.theta", 45}}}, {"set", {{"material.kn", -1}}}}, "set.material.kn");
  refused({{"where", {{"protocol.theta", 45}}}, {"set", {{"protocol.theta", 45}}}}, "set");
  refused({{"members", {"0123456789abcdef"}}}, "members");
  refused({{"everything", true}}, "everything");
  refused({{"where", {{"protocol.theta", 45}}}, {"priority", "high"}}, "priority");
  refused(json::object(), "where");
  EXPECT_EQ(stored(data, stream, "member_added"), added);
  EXPECT_EQ(c.Post("/v1/campaigns/0123456789abcdef/rerun", body.dump(), "application/json")->status, 404);
  // two members in one request: each re-run names its own member
  std::vector<std::string> grid;
  for (const json& row : table["rows"]) {
    if (row["rerun_of"].is_null()) grid.push_back(row["job"]);
  }
  ASSERT_EQ(grid.size(), 2u);
  const json both = post_json(c, base + "/rerun",
                              json{{"members", grid}, {"set", {{"material.kn", 1.2e4}, {"numerics.max_steps", 20000}}}}.dump(),
                              201);
  ASSERT_EQ(both["reruns"].size(), 2u) << both.dump();
  std::vector<std::string> of_both;
  for (const json& r : both["reruns"]) of_both.push_back(r["rerun_of"]);
  std::sort(of_both.begin(), of_both.end());
  std::sort(grid.begin(), grid.end());
  EXPECT_EQ(of_both, grid);
  EXPECT_EQ(stored(data, stream, "member_added"), added + 2);
  ASSERT_EQ(wait_campaign(c, id, "completed")["state"], "completed") << d.log();
}

TEST(CampaignClient, SubmitWaitStatusTableFitsAndReport) {
  TempDaemon d;
  const auto chute = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "campaign");
    args.push_back("--server");
    args.push_back(d.url());
    return chute::e2e::run_program(CHUTE_BIN, args, 120);
  };
  const std::string file = (d.folder() / "c.json").string();
  std::ofstream(file) << campaign_doc("cli", {{"protocol.theta", {50}}, {"seed", {1, 2}}}).dump();
  auto f = chute({"submit", file, "--wait"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const std::string id = f.out.substr(0, f.out.find('\n'));
  EXPECT_EQ(id.size(), 16u);
  EXPECT_NE(f.err.find("estimated CPU time"), std::string::npos) << f.err;
  EXPECT_NE(f.out.find("completed"), std::string::npos) << f.out;
  f = chute({"status", id});
  EXPECT_EQ(f.exit_code, 0);
  EXPECT_NE(f.out.find("finished 2"), std::string::npos) << f.out;
  f = chute({"table", id, "--csv"});
  EXPECT_EQ(f.exit_code, 0);
  EXPECT_EQ(std::count(f.out.begin(), f.out.end(), '\n'), 3);
  f = chute({"fits", id});
  EXPECT_EQ(f.exit_code, 0);
  EXPECT_NE(f.out.find("l_over_W_vs_tan_theta"), std::string::npos) << f.out;
  const auto out = d.folder() / "report";
  f = chute({"report", id, "-o", out.string()});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  for (const char* name : {"report.md", "table.csv", "table.json", "fits.json", "phase_diagram.svg", "l_over_W.svg",
                           "kappa.svg", "lambda_vs_h.svg"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(out / name)) << name;
  }
  // offline, from the report's own table.json: the same files, byte for byte
  const auto redrawn = d.folder() / "redrawn";
  f = chute({"report", "--table", (out / "table.json").string(), "-o", redrawn.string()});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  std::size_t compared = 0;
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    EXPECT_EQ(slurp(e.path()), slurp(redrawn / e.path().filename())) << e.path().filename();
    ++compared;
  }
  EXPECT_EQ(compared, 4u + chute::analysis::figure_names().size());
  // a file that is no table is refused
  f = chute({"report", "--table", (out / "report.md").string(), "-o", redrawn.string()});
  EXPECT_EQ(f.exit_code, 3) << f.err;
  // a re-run from the command line
  f = chute({"rerun", id, "--where", "seed=2", "--set", "material.kn=1.5e4", "--set", "numerics.max_steps=20000",
             "--priority", "3"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_EQ(f.out.size(), 17u) << f.out;
  auto api = d.client();
  EXPECT_EQ(get_json(api, "/v1/jobs/" + f.out.substr(0, 16))["priority"], 3);
  EXPECT_NE(f.err.find("a re-run of"), std::string::npos) << f.err;
  f = chute({"rerun", id, "--where", "seed"});
  EXPECT_EQ(f.exit_code, 2) << f.err;
  std::ifstream md(out / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| l_over_W_vs_tan_theta | mu_b_l |"), std::string::npos) << text;
  EXPECT_NE(text.find("| 0.32 |"), std::string::npos);
  // a bad axis is refused by the client, naming it, exit 3
  std::ofstream(file) << campaign_doc("bad", {{"geometry.Width", {5}}}).dump();
  f = chute({"submit", file});
  EXPECT_EQ(f.exit_code, 3);
  EXPECT_NE(f.err.find("axes.geometry.Width"), std::string::npos) << f.err;
  EXPECT_EQ(chute({"status", "0123456789abcdef"}).exit_code, 6);
}
