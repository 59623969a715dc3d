// The real daemon over raw HTTP: submit → poll → profiles, duplicates, cancel and resume,
// every refused request, SIGKILL and SIGTERM with restart, replay, and 200 concurrent clients.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "e2e/daemon.hpp"
#include "server/events.hpp"
#include "server/sqlite_store.hpp"
#include "server/test_util.hpp"

using namespace chute::e2e;
using nlohmann::json;
namespace srv = chute::server;

namespace {

std::vector<srv::Event> stored_events(const std::filesystem::path& data) {
  srv::SqliteEventStore store(data / "events.sqlite", srv::Durability::normal);
  return store.read_all();
}

std::map<std::string, std::vector<std::string>> types_by_job(const std::vector<srv::Event>& log) {
  std::map<std::string, std::vector<std::string>> out;
  for (const srv::Event& e : log) out[e.stream].push_back(e.type);
  return out;
}

std::size_t count(const std::vector<std::string>& v, const char* what) {
  return static_cast<std::size_t>(std::count(v.begin(), v.end(), what));
}

// The result without what depends on the wall clock or the job.
json physics(json result) {
  result.erase("performance");
  result.erase("job");
  return result;
}

bool running_with_steps(httplib::Client& c, const std::string& id) {
  const json j = get_json(c, "/v1/jobs/" + id);
  return j["status"] == "running" && j["progress"]["step"].get<std::uint64_t>() > 0;
}

}  // namespace

TEST(Daemon, RunsASubmittedJobAndServesItsProfiles) {
  TempDaemon d;
  auto c = d.client();
  EXPECT_EQ(get_json(c, "/v1/health")["status"], "ok");

  auto r = c.Post("/v1/jobs", chute::e2e::steady_spec(1), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json job = json::parse(r->body);
  const std::string id = job["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(job["spec"]["geometry"]["N"], 150);

  const json done = wait_final(c, id);
  EXPECT_EQ(done["status"], "completed");
  EXPECT_EQ(done["phase"], "done");
  EXPECT_DOUBLE_EQ(done["progress"]["fraction"].get<double>(), 1.0);
  EXPECT_TRUE(done["steady_at"].is_number());
  EXPECT_EQ(done["starts"], 1);
  EXPECT_EQ(done["result"]["available"], true);
  EXPECT_EQ(done["result"]["provisional"], false);

  auto p = c.Get("/v1/jobs/" + id + "/profiles");
  ASSERT_TRUE(p);
  ASSERT_EQ(p->status, 200);
  EXPECT_EQ(p->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(p->get_header_value("X-Chute-Provisional"), "false");
  const json result = json::parse(p->body);
  EXPECT_EQ(result["provisional"], false);
  EXPECT_EQ(result["status"], "steady");
  EXPECT_EQ(result["job"], id);
  EXPECT_EQ(result["steps"], done["progress"]["step"]);
  EXPECT_TRUE(result["profiles"].is_object());
  EXPECT_TRUE(result["scalars"].is_object());

  ASSERT_FALSE(done["checkpoints"].empty());
  auto h5 = c.Get("/v1/jobs/" + id + "/checkpoint");
  ASSERT_TRUE(h5);
  ASSERT_EQ(h5->status, 200);
  EXPECT_EQ(h5->get_header_value("Content-Type"), "application/x-hdf5");
  EXPECT_EQ(h5->body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));

  const json evs = get_json(c, "/v1/jobs/" + id + "/events");
  ASSERT_GE(evs["events"].size(), 4u);
  EXPECT_EQ(evs["events"][0]["type"], "submitted");
  EXPECT_EQ(evs["events"][0]["version"], 1);
  EXPECT_EQ(evs["events"].back()["type"], "completed");
  const json tail = get_json(c, "/v1/jobs/" + id + "/events?after=2");
  EXPECT_EQ(tail["events"][0]["version"], 3);
  EXPECT_EQ(tail["events"].size() + 2, evs["events"].size());

  auto m = c.Get("/v1/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("chute_jobs{status=\"completed\"} 1"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("chute_events_appended_total"), std::string::npos);
  EXPECT_EQ(d.stop(), 0);
}

TEST(Daemon, ASecondSubmissionOfTheSameSpecAndSeedReturnsTheFirstJob) {
  TempDaemon d({"--workers", "0"});
  auto c = d.client();
  const json first = post_json(c, "/v1/jobs", tiny_spec(1), 201);
  const json again = post_json(c, "/v1/jobs", tiny_spec(1), 200);
  EXPECT_EQ(again["id"], first["id"]);
  // the same spec with its defaults spelled out, keys in another order
  json spelled = json::parse(tiny_spec(1));
  spelled["name"] = "chute";
  spelled["material"]["en"] = 0.88;
  spelled["geometry"]["polydispersity"] = 0.2;
  EXPECT_EQ(post_json(c, "/v1/jobs", spelled.dump(2), 200)["id"], first["id"]);
  EXPECT_NE(post_json(c, "/v1/jobs", tiny_spec(2), 201)["id"], first["id"]);
  EXPECT_EQ(get_json(c, "/v1/jobs")["total"], 2);
  EXPECT_EQ(get_json(c, "/v1/jobs/" + first["id"].get<std::string>() + "/events")["events"].size(), 1u);
}

TEST(Daemon, CancelStopsARunningJobAndResumeContinuesIt) {
  TempDaemon d;
  auto c = d.client();
  const std::string id = post_json(c, "/v1/jobs", endless_spec(1), 201)["id"];
  ASSERT_TRUE(wait_for([&] { return running_with_steps(c, id); }));

  auto r = c.Post("/v1/jobs/" + id + "/cancel", "", "application/json");
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->status == 202 || r->status == 200) << r->status;
  const json cancelled = wait_final(c, id, 20);
  EXPECT_EQ(cancelled["status"], "cancelled");
  const json again = post_json(c, "/v1/jobs/" + id + "/cancel", "", 409);
  EXPECT_EQ(again["error"]["code"], "invalid_transition");

  auto p = c.Get("/v1/jobs/" + id + "/profiles");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->status, 200);
  EXPECT_EQ(json::parse(p->body)["provisional"], true);
  EXPECT_EQ(p->get_header_value("X-Chute-Provisional"), "true");

  EXPECT_EQ(post_json(c, "/v1/jobs/" + id + "/resume", "", 202)["status"], "queued");
  ASSERT_TRUE(wait_for([&] {
    const json j = get_json(c, "/v1/jobs/" + id);
    return j["status"] == "running" && j["resumes"] == 1;
  }));
  EXPECT_EQ(post_json(c, "/v1/jobs/" + id + "/resume", "", 409)["error"]["code"], "invalid_transition");
  post_json(c, "/v1/jobs/" + id + "/cancel", "", 202);
  EXPECT_EQ(wait_final(c, id, 20)["status"], "cancelled");
  EXPECT_EQ(get_json(c, "/v1/jobs/" + id)["starts"], 1);
}

// Each malformed, invalid or impossible request gets its status and a JSON error naming
// the field; none of them makes a job or hurts the daemon.
TEST(Daemon, EveryBadRequestGetsItsStatusAndAJsonError) {
  TempDaemon d({"--workers", "0", "--max-body", "4096", "--max-grains", "1000"});
  auto c = d.client();
  const std::string queued = post_json(c, "/v1/jobs", tiny_spec(1), 201)["id"];

  struct Case {
    std::string method, path, type, body;
    int status;
    std::string code, field, message_part;
  };
  const std::string nested = std::string(100, '[') + std::string(100, ']');
  const std::vector<Case> cases = {
      {"POST", "/v1/jobs", "text/plain", tiny_spec(5), 415, "unsupported_media_type", "", "application/json"},
      {"POST", "/v1/jobs", "application/json", R"({"geometry":)", 400, "malformed_json", "", "not JSON"},
      {"POST", "/v1/jobs", "application/json", "", 400, "malformed_json", "", "not JSON"},
      {"POST", "/v1/jobs", "application/json", nested, 400, "malformed_json", "", "nested deeper"},
      {"POST", "/v1/jobs", "application/json", "[1,2]", 400, "invalid_spec", "spec", "JSON object"},
      {"POST", "/v1/jobs", "application/json", R"({"material":{"kn":-1}})", 400, "invalid_spec", "material.kn",
       "must be > 0"},
      {"POST", "/v1/jobs", "application/json", R"({"geometry":{"W":"wide"}})", 400, "invalid_spec", "geometry.W",
       "number"},
      {"POST", "/v1/jobs", "application/json", R"({"bogus":1})", 400, "invalid_spec", "bogus", "unknown field"},
      {"POST", "/v1/jobs", "application/json", R"({"priority":"high"})", 400, "invalid_spec", "priority", "integer"},
      {"POST", "/v1/jobs", "application/json", R"({"geometry":{"W":3,"Lx":6,"N":5000}})", 400, "limit_exceeded",
       "geometry.N", "at most 1000 grains"},
      {"POST", "/v1/jobs", "application/json", R"({"name":")" + std::string(5000, 'x') + R"("})", 413,
       "payload_too_large", "", "limit"},
      {"GET", "/v1/jobs/0123456789abcdef", "", "", 404, "not_found", "", "no job"},
      {"GET", "/v1/jobs/%2e%2e", "", "", 404, "not_found", "", "no job"},
      {"GET", "/v1/jobs/../../etc/passwd", "", "", 404, "not_found", "", ""},
      {"GET", "/v1/nothing-here", "", "", 404, "not_found", "", "no route"},
      {"GET", "/v1/jobs?status=bogus", "", "", 400, "invalid_parameter", "status", "unknown status"},
      {"GET", "/v1/jobs?limit=0", "", "", 400, "invalid_parameter", "limit", "integer"},
      {"GET", "/v1/jobs/" + queued + "/events?after=x", "", "", 400, "invalid_parameter", "after", "integer"},
      {"GET", "/v1/jobs/" + queued + "/profiles", "", "", 409, "not_ready", "", "queued"},
      {"GET", "/v1/jobs/" + queued + "/checkpoint", "", "", 404, "no_checkpoint", "", "no checkpoint"},
      {"POST", "/v1/jobs/" + queued + "/resume", "", "", 409, "invalid_transition", "", "only cancelled"},
      {"DELETE", "/v1/jobs", "", "", 405, "method_not_allowed", "", "GET, POST"},
      {"PUT", "/v1/jobs/" + queued, "application/json", "{}", 405, "method_not_allowed", "", "GET"},
      {"GET", "/v1/jobs/" + queued + "/cancel", "", "", 405, "method_not_allowed", "", "POST"},
      {"POST", "/v1/health", "application/json", "{}", 405, "method_not_allowed", "", "GET"},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.method + " " + k.path + " " + k.body.substr(0, 60));
    httplib::Result r = k.method == "GET"      ? c.Get(k.path)
                        : k.method == "DELETE" ? c.Delete(k.path)
                        : k.method == "PUT"    ? c.Put(k.path, k.body, k.type)
                        : k.type.empty()       ? c.Post(k.path, httplib::Headers{}, k.body, "")
                                               : c.Post(k.path, k.body, k.type);
    ASSERT_TRUE(r) << httplib::to_string(r.error());
    EXPECT_EQ(r->status, k.status) << r->body;
    const json e = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(e.is_object() && e.contains("error")) << r->body;
    EXPECT_EQ(e["error"]["code"], k.code);
    if (k.field.empty()) EXPECT_TRUE(e["error"]["field"].is_null());
    else EXPECT_EQ(e["error"]["field"], k.field);
    EXPECT_NE(e["error"]["message"].get<std::string>().find(k.message_part), std::string::npos) << r->body;
  }
  EXPECT_EQ(c.Delete("/v1/jobs")->get_header_value("Allow"), "GET, POST");

  // below the client library: no content type at all, and a request that is not HTTP
  const std::string body = tiny_spec(6);
  const std::string untyped = chute::e2e::raw_http(
      d.port(), "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: " +
                    std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_EQ(untyped.rfind("HTTP/1.1 415", 0), 0u) << untyped;
  EXPECT_NE(untyped.find("got 'nothing'"), std::string::npos) << untyped;
  const std::string garbage = chute::e2e::raw_http(d.port(), "HELLO THERE\r\n\r\n");
  EXPECT_EQ(garbage.rfind("HTTP/1.1 400", 0), 0u) << garbage;
  EXPECT_NE(garbage.find("\"error\""), std::string::npos) << garbage;
  EXPECT_EQ(get_json(c, "/v1/health")["status"], "ok");
  EXPECT_EQ(get_json(c, "/v1/jobs")["total"], 1);
  EXPECT_EQ(d.stop(), 0);
}

// kill -9 while one job runs and two wait, then damage the newest checkpoint: after the
// restart every job runs to its result exactly once, the interrupted one resumed from the
// newest checkpoint that still verifies, and its result equals an uninterrupted run's.
TEST(Daemon, AfterSigkillEveryJobEndsOnceAndTheResultMatchesAnUninterruptedRun) {
  chute::test::TempDir dir;
  const std::string a_spec = chute::e2e::checkpointed_spec(11, 30000, 2.0);
  Daemon reference(dir.path() / "reference");
  auto rc = reference.client();
  const std::string ref_id = post_json(rc, "/v1/jobs", a_spec, 201)["id"];

  Daemon d(dir.path() / "data");
  auto c = d.client();
  const std::string a = post_json(c, "/v1/jobs", a_spec, 201)["id"];
  const std::string b = post_json(c, "/v1/jobs", tiny_spec(12), 201)["id"];
  const std::string q = post_json(c, "/v1/jobs", tiny_spec(13), 201)["id"];
  EXPECT_EQ(a, ref_id);
  ASSERT_TRUE(wait_for([&] { return get_json(c, "/v1/jobs/" + a)["checkpoints"].size() >= 3; }));
  EXPECT_EQ(get_json(c, "/v1/jobs/" + b)["status"], "queued");
  d.kill9();

  // a torn newest checkpoint: the resume must fall back to the one before
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(d.data_dir() / "jobs" / a)) {
    if (e.path().extension() == ".h5") files.push_back(e.path());
  }
  ASSERT_GE(files.size(), 2u);
  std::sort(files.begin(), files.end());
  std::filesystem::resize_file(files.back(), std::filesystem::file_size(files.back()) / 2);

  d.start();
  auto c2 = d.client();
  for (const std::string& id : {a, b, q}) EXPECT_NE(wait_final(c2, id)["status"], "failed") << id;
  EXPECT_EQ(get_json(c2, "/v1/jobs")["total"], 3);
  const json a_job = get_json(c2, "/v1/jobs/" + a);
  EXPECT_EQ(a_job["starts"], 1);
  EXPECT_EQ(a_job["resumes"], 1);
  ASSERT_EQ(a_job["rejected_checkpoints"].size(), 1u);
  EXPECT_NE(a_job["rejected_checkpoints"][0].get<std::string>().find(files.back().filename().string()), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(files.back().string() + ".rejected"));
  json resumed;
  const json a_events = get_json(c2, "/v1/jobs/" + a + "/events");
  for (const json& e : a_events["events"]) {
    if (e["type"] == "resumed") resumed = e["data"];
  }
  EXPECT_EQ(resumed["checkpoint"], files[files.size() - 2].filename().string());
  EXPECT_GT(resumed["step"].get<std::uint64_t>(), 0u);

  wait_final(rc, ref_id);
  const json ours = json::parse(c2.Get("/v1/jobs/" + a + "/profiles")->body);
  const json theirs = json::parse(rc.Get("/v1/jobs/" + ref_id + "/profiles")->body);
  EXPECT_TRUE(physics(ours) == physics(theirs));
  EXPECT_EQ(ours["steps"], theirs["steps"]);
  EXPECT_EQ(d.stop(), 0);
  EXPECT_EQ(reference.stop(), 0);

  const auto types = types_by_job(stored_events(d.data_dir()));
  ASSERT_EQ(types.size(), 3u);
  for (const auto& [id, t] : types) {
    SCOPED_TRACE(id);
    EXPECT_EQ(count(t, srv::ev::kSubmitted), 1u);
    EXPECT_EQ(count(t, srv::ev::kStarted), 1u);
    EXPECT_EQ(count(t, srv::ev::kResultPublished), 1u);
    EXPECT_EQ(count(t, srv::ev::kSuspended), id == a ? 1u : 0u);
    EXPECT_EQ(count(t, srv::ev::kResumed), id == a ? 1u : 0u);
    EXPECT_EQ(count(t, srv::ev::kCheckpointRejected), id == a ? 1u : 0u);
  }
}

TEST(Daemon, SigtermSuspendsTheRunningJobAndTheNextStartResumesIt) {
  TempDaemon d;
  auto c = d.client();
  const std::string id = post_json(c, "/v1/jobs", endless_spec(2), 201)["id"];
  ASSERT_TRUE(wait_for([&] { return running_with_steps(c, id); }));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(d.stop(SIGTERM), 0) << d.log();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);

  const auto log = stored_events(d.data_dir());
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log.back().type, srv::ev::kSuspended);
  EXPECT_EQ(json::parse(log.back().data)["reason"], "shutdown");

  d.start();
  auto c2 = d.client();
  ASSERT_TRUE(wait_for([&] {
    const json j = get_json(c2, "/v1/jobs/" + id);
    return j["status"] == "running" && j["resumes"] == 1;
  }));
  post_json(c2, "/v1/jobs/" + id + "/cancel", "", 202);
  EXPECT_EQ(wait_final(c2, id, 20)["status"], "cancelled");
  EXPECT_EQ(d.stop(), 0);
}

TEST(Daemon, ARestartReplaysTheLogIntoTheSameJobTable) {
  TempDaemon d;
  auto c = d.client();
  std::vector<std::string> ids;
  for (int seed = 1; seed <= 3; ++seed) ids.push_back(post_json(c, "/v1/jobs", tiny_spec(seed, 600), 201)["id"]);
  for (const auto& id : ids) wait_final(c, id);
  const std::string cancelled = post_json(c, "/v1/jobs", endless_spec(4), 201)["id"];
  auto r = c.Post("/v1/jobs/" + cancelled + "/cancel", "", "application/json");
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->status == 200 || r->status == 202) << r->status;
  wait_final(c, cancelled, 20);
  const json before = get_json(c, "/v1/jobs?limit=1000");
  EXPECT_EQ(d.stop(), 0);

  d.start();
  auto c2 = d.client();
  const json after = get_json(c2, "/v1/jobs?limit=1000");
  EXPECT_EQ(after["total"], 4);
  EXPECT_EQ(before, after);
  EXPECT_EQ(d.stop(), 0);
}

// 8 clients submit 25 jobs each and poll between submissions. No event is lost: every job
// exists, ends, and its stream's versions are 1, 2, 3, ... Latencies are recorded.
TEST(Daemon, TwoHundredConcurrentSubmissionsAndPollsLoseNoEvent) {
  TempDaemon d({"--workers", "2", "--http-threads", "8"});
  constexpr int kClients = 8, kEach = 25;
  std::mutex mu;
  std::vector<double> latency_ms;
  std::vector<std::string> ids;
  std::atomic<int> failures{0};
  std::vector<std::thread> clients;
  for (int t = 0; t < kClients; ++t) {
    clients.emplace_back([&, t] {
      auto c = d.client();
      for (int k = 0; k < kEach; ++k) {
        const int seed = 1000 + t * kEach + k;
        auto t0 = std::chrono::steady_clock::now();
        auto r = c.Post("/v1/jobs", tiny_spec(seed, 200), "application/json");
        auto t1 = std::chrono::steady_clock::now();
        if (!r || r->status != 201) {
          ++failures;
          continue;
        }
        const std::string id = json::parse(r->body)["id"];
        auto g = c.Get("/v1/jobs/" + id);
        auto t2 = std::chrono::steady_clock::now();
        auto l = c.Get("/v1/jobs?limit=20");
        auto t3 = std::chrono::steady_clock::now();
        if (!g || g->status != 200 || !l || l->status != 200) ++failures;
        std::lock_guard lock(mu);
        ids.push_back(id);
        for (double ms : {std::chrono::duration<double, std::milli>(t1 - t0).count(),
                          std::chrono::duration<double, std::milli>(t2 - t1).count(),
                          std::chrono::duration<double, std::milli>(t3 - t2).count()}) {
          latency_ms.push_back(ms);
        }
      }
    });
  }
  for (auto& th : clients) th.join();
  EXPECT_EQ(failures.load(), 0);
  ASSERT_EQ(ids.size(), static_cast<std::size_t>(kClients * kEach));

  auto c = d.client();
  for (const auto& id : ids) wait_final(c, id, 90);
  EXPECT_EQ(get_json(c, "/v1/jobs?limit=1")["total"], kClients * kEach);
  EXPECT_EQ(d.stop(), 0);

  std::sort(latency_ms.begin(), latency_ms.end());
  auto pct = [&](double p) { return latency_ms[static_cast<std::size_t>(p * (latency_ms.size() - 1))]; };
  RecordProperty("latency_ms_p50", std::to_string(pct(0.5)));
  RecordProperty("latency_ms_p95", std::to_string(pct(0.95)));
  RecordProperty("latency_ms_max", std::to_string(latency_ms.back()));

  std::map<std::string, std::int64_t> version;
  const auto log = stored_events(d.data_dir());
  for (const srv::Event& e : log) EXPECT_EQ(e.version, ++version[e.stream]) << e.stream;
  EXPECT_EQ(version.size(), ids.size());
  for (const auto& [id, t] : types_by_job(log)) {
    EXPECT_EQ(count(t, srv::ev::kSubmitted), 1u) << id;
    EXPECT_EQ(count(t, srv::ev::kStarted), 1u) << id;
    EXPECT_EQ(t.back(), srv::ev::kCapped) << id;
  }
}

TEST(Daemon, WithATokenFileEveryRequestNeedsTheBearerToken) {
  chute::test::TempDir dir;
  const auto token_file = dir.path() / "token";
  std::ofstream(token_file) << "e2e-token-0123456789abcdef\n";
  Daemon d(dir.path() / "data", {"--token-file", token_file.string()});
  auto c = d.client();
  auto none = c.Get("/v1/health");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(json::parse(none->body)["error"]["code"], "unauthorized");
  c.set_bearer_token_auth("wrong-token-0123456789abcdef");
  EXPECT_EQ(c.Get("/v1/health")->status, 401);
  c.set_bearer_token_auth("e2e-token-0123456789abcdef");
  EXPECT_EQ(c.Get("/v1/health")->status, 200);
  EXPECT_EQ(c.Post("/v1/jobs", tiny_spec(1), "application/json")->status, 201);
  EXPECT_EQ(d.stop(), 0);
}

TEST(Daemon, RefusesToListenBeyondLoopbackWithoutAToken) {
  chute::test::TempDir dir;
  const auto f = chute::e2e::run_program(CHUTED_BIN, {"--data", (dir.path() / "d").string(), "--listen", "0.0.0.0:0"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("--token-file"), std::string::npos) << f.err;
}

TEST(Daemon, RefusesASecondDaemonOnTheSameDataDirectory) {
  TempDaemon d;
  const auto f = chute::e2e::run_program(CHUTED_BIN, {"--data", d.data_dir().string(), "--listen", "127.0.0.1:0"});
  EXPECT_EQ(f.exit_code, 1);
  EXPECT_NE(f.err.find("in use by another chuted"), std::string::npos) << f.err;
  EXPECT_EQ(d.stop(), 0);
}

TEST(Daemon, RefusesAPortAnotherDaemonListensOn) {
  TempDaemon d;
  const auto f = chute::e2e::run_program(
      CHUTED_BIN, {"--data", (d.folder() / "other").string(), "--listen", "127.0.0.1:" + std::to_string(d.port())});
  EXPECT_EQ(f.exit_code, 1);
  EXPECT_NE(f.err.find("cannot listen"), std::string::npos) << f.err;
  EXPECT_EQ(d.stop(), 0);
}
