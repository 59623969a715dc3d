#include "server/http_api.hpp"

#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <memory>
#include <optional>
#include <thread>
#include <nlohmann/json.hpp>

#include "chute/spec/spec_json.hpp"
#include "server/campaigns.hpp"
#include "server/dashboard_route.hpp"
#include "server/http_errors.hpp"
#include "server/http_front.hpp"
#include "server/http_stream.hpp"
#include "server/job_json.hpp"
#include "server/job_service.hpp"
#include "server/openapi_route.hpp"
#include "server/run_source.hpp"

namespace chute::server {

using httplib::Request;
using httplib::Response;
using nlohmann::json;

namespace {

constexpr const char* kJson = "application/json";

// What a client sent, shortened and printable, for messages.
std::string excerpt(const std::string& s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  return s.size() > 40 ? out + "..." : out;
}

std::string job_id(const Request& req) {
  const std::string id = req.matches[1];
  if (!valid_job_id(id)) throw HttpError{404, "not_found", "no job '" + excerpt(id) + "'", ""};
  return id;
}

template <class T>
T query_int(const Request& req, const char* name, T fallback, T lo, T hi) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  T out{};
  const char* end = v.data() + v.size();
  auto [p, ec] = std::from_chars(v.data(), end, out);
  if (ec != std::errc() || p != end || out < lo || out > hi) {
    throw HttpError{400, "invalid_parameter",
                    "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                        excerpt(v) + "'",
                    name};
  }
  return out;
}

// The media type of the request, lowercase, without parameters.
std::string media_type(const Request& req) {
  std::string t = req.get_header_value("Content-Type");
  t = t.substr(0, t.find(';'));
  t.erase(std::remove_if(t.begin(), t.end(), [](unsigned char c) { return std::isspace(c); }), t.end());
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  return t;
}

// Deepest nesting of arrays and objects in a JSON text (strings skipped), to refuse
// documents that would only cost stack and memory.
int json_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

// POST /v1/jobs: the body is the spec, with an optional top-level integer "priority".
void submit(JobService& svc, const HttpOptions& opt, const Request& req, Response& res) {
  const std::string type = media_type(req);
  if (type != kJson) {
    throw HttpError{415, "unsupported_media_type",
                    "POST /v1/jobs takes application/json, got '" + (type.empty() ? "nothing" : excerpt(type)) + "'",
                    ""};
  }
  if (json_depth(req.body) > opt.max_json_depth) {
    throw HttpError{400, "malformed_json", "nested deeper than " + std::to_string(opt.max_json_depth) + " levels", ""};
  }
  json body;
  try {
    body = parse_spec_document(req.body);  // a number beyond a double: SpecError naming the field
  } catch (const json::parse_error& e) {
    throw HttpError{400, "malformed_json", std::string("the body is not JSON: ") + e.what(), ""};
  }
  int priority = 0;
  if (body.is_object()) {
    if (auto it = body.find("priority"); it != body.end()) {
      constexpr std::int64_t kMax = 1000000;
      // an unsigned value beyond INT64_MAX would read as a negative one
      if (!it->is_number_integer() || (it->is_number_unsigned() && it->get<std::uint64_t>() > kMax) ||
          it->get<std::int64_t>() < -kMax || it->get<std::int64_t>() > kMax) {
        throw HttpError{400, "invalid_spec",
                        "must be an integer in [-1000000, 1000000] (higher runs first), got " + excerpt(it->dump()),
                        "priority"};
      }
      priority = static_cast<int>(it->get<std::int64_t>());
      body.erase(it);
    }
  }
  const Spec spec = from_json_value(body);
  const SubmitOutcome out = svc.submit(spec, priority);
  res.set_header("Location", "/v1/jobs/" + out.job.job.id);
  send(res, out.created ? 201 : 200, job_json(out.job, true));
}

void list(JobService& svc, const Request& req, Response& res) {
  std::optional<JobStatus> status;
  if (req.has_param("status")) {
    const std::string s = req.get_param_value("status");
    status = job_status_from(s);
    if (!status) {
      throw HttpError{400, "invalid_parameter",
                      "unknown status '" + excerpt(s) +
                          "' (queued, running, cancelling, cancelled, completed, jammed, not_steady, capped, failed)",
                      "status"};
    }
  }
  const auto limit = query_int<std::size_t>(req, "limit", 50, 1, 1000);
  const auto offset = query_int<std::size_t>(req, "offset", 0, 0, SIZE_MAX / 2);
  send(res, 200, job_page_json(svc.list(status, offset, limit), offset, limit));
}

void stream_file(Response& res, const std::filesystem::path& path, const std::string& download_name) {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!*in || ec) throw HttpError{404, "no_checkpoint", "the checkpoint file is gone", ""};
  res.set_header("Content-Disposition", "attachment; filename=\"" + download_name + "\"");
  res.set_content_provider(static_cast<std::size_t>(size), "application/x-hdf5",
                           [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             char buf[64 * 1024];
                             in->seekg(static_cast<std::streamoff>(offset));
                             const auto n = static_cast<std::streamsize>(std::min(length, sizeof buf));
                             in->read(buf, n);
                             const auto got = in->gcount();
                             return got > 0 && sink.write(buf, static_cast<std::size_t>(got));
                           });
}

const char* default_code(int status) {
  switch (status) {
    case 400: return "bad_request";
    case 401: return "unauthorized";
    case 404: return "not_found";
    case 405: return "method_not_allowed";
    case 408: return "request_timeout";
    case 413: return "payload_too_large";
    case 414: return "uri_too_long";
    case 415: return "unsupported_media_type";
    case 503: return "unavailable";
    default: return status >= 500 ? "internal" : "error";
  }
}

// Compares in a time that depends on the expected secret's length only.
bool same_secret(const std::string& given, const std::string& expected) {
  std::size_t diff = given.size() ^ expected.size();
  for (std::size_t i = 0; i < expected.size(); ++i) {
    diff |= static_cast<unsigned char>(i < given.size() ? given[i] : 0) ^ static_cast<unsigned char>(expected[i]);
  }
  return diff == 0;
}

// The credentials of an "Authorization: <scheme> <credentials>" header whose scheme is
// Bearer, in any case (RFC 7235); nothing for another scheme.
std::optional<std::string> bearer_credentials(const std::string& header) {
  const auto blank = [](char c) { return c == ' ' || c == '\t'; };
  std::size_t i = 0;
  while (i < header.size() && blank(header[i])) ++i;
  const std::size_t scheme = i;
  while (i < header.size() && !blank(header[i])) ++i;
  std::string name = header.substr(scheme, i - scheme);
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  if (name != "bearer" || i == header.size()) return std::nullopt;
  while (i < header.size() && blank(header[i])) ++i;
  std::size_t end = header.size();
  while (end > i && blank(header[end - 1])) --end;
  return header.substr(i, end - i);
}

// A route and the methods it answers; every other method gets 405.
struct Route {
  std::string pattern;
  std::vector<std::string> methods;
};

// Without the bearer token nothing but the dashboard's files is answered (401).
void install_token_check(httplib::Server& svr, const std::string& token) {
  svr.set_pre_routing_handler([expected = token](const Request& req, Response& res) {
    const std::optional<std::string> given = bearer_credentials(req.get_header_value("Authorization"));
    if (is_dashboard_path(req.path) || (given && same_secret(*given, expected))) {
      return httplib::Server::HandlerResponse::Unhandled;  // the dashboard's files hold no data
    }
    res.set_header("WWW-Authenticate", "Bearer realm=\"chuted\"");
    send_error(res, {401, "unauthorized", "this server needs 'Authorization: Bearer <token>'", ""});
    return httplib::Server::HandlerResponse::Handled;
  });
}

// JSON errors for what no route answers, for bodies the front cut, and for exceptions.
void install_error_handlers(httplib::Server& svr) {
  svr.set_error_handler([](const Request& req, Response& res) {
    if (const int cut = cut_body_status(); cut != 0) {
      // the library says 400 for a body the front cut; the connection closes after this answer
      res.status = cut;
      res.set_header("Connection", "close");
      send(res, cut,
           error_json(default_code(cut), cut == 413 ? "the request body exceeds this server's limit"
                                                    : "the request body did not arrive in time"));
      return;
    }
    if (!res.body.empty()) return;
    std::string message;
    switch (res.status) {
      case 404: message = "no route " + req.method + " " + excerpt(req.path); break;
      case 413: message = "the request body exceeds this server's limit"; break;
      case 400: message = "the request is not valid HTTP"; break;
      default: message = "HTTP status " + std::to_string(res.status); break;
    }
    send(res, res.status, error_json(default_code(res.status), message));
  });
  svr.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
    std::string what = "unexpected error";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    send(res, 500, error_json("internal", what));
  });
}

// GET /v1/campaigns/{id}/events: a page of the campaign's events, or their stream.
void install_campaign_events_route(httplib::Server& svr, CampaignService& cs) {
  const std::string id = "([^/]+)";
  svr.Get("/v1/campaigns/" + id + "/events", guarded([&cs](const Request& q, Response& r) {
            const std::string cid = q.matches[1];
            if (!valid_job_id(cid)) throw HttpError{404, "not_found", "no campaign " + excerpt(cid), ""};
            if (wants_event_stream(q)) {
              EventSource src;
              src.what = "campaign " + cid;
              src.check = [&cs, cid] { cs.version_and_end(cid); };  // 404 before any byte
              src.read = [&cs, cid](std::int64_t after, std::size_t limit) { return cs.events(cid, after, limit); };
              src.final_state = [&cs, cid]() -> std::optional<EventSource::End> {
                const auto [version, end] = cs.version_and_end(cid);
                if (end.empty()) return std::nullopt;
                return EventSource::End{version, {{"campaign", cid}, {"state", end}}};
              };
              src.wait = [](std::int64_t, std::chrono::milliseconds timeout) {
                std::this_thread::sleep_for(timeout);  // the watcher appends at most every poll
              };
              return stream_source(std::move(src), q, r);
            }
            const auto after = query_int<std::int64_t>(q, "after", 0, 0, INT64_MAX);
            const auto limit = query_int<std::size_t>(q, "limit", 1000, 1, 10000);
            const std::vector<Event> page = cs.events(cid, after, limit);
            std::int64_t last = page.empty() ? 0 : page.back().version;
            last = std::max(last, cs.version_and_end(cid).first);
            nlohmann::json list = nlohmann::json::array();
            for (const Event& e : page) list.push_back(event_json(e));
            send(r, 200, nlohmann::json{{"campaign", cid}, {"events", list}, {"last_version", last}});
          }));
}

// /v1/jobs and its sub-routes, /v1/health, /v1/metrics, the OpenAPI document and the dashboard.
void install_job_routes(httplib::Server& svr, JobService& svc, const HttpOptions& opt) {
  const std::string id = "([^/]+)";
  svr.Post("/v1/jobs", guarded([&svc, opt](const Request& q, Response& r) { submit(svc, opt, q, r); }));
  svr.Get("/v1/jobs", guarded([&svc](const Request& q, Response& r) { list(svc, q, r); }));
  svr.Get("/v1/jobs/" + id, guarded([&svc](const Request& q, Response& r) {
            const std::optional<JobSnapshot> s = svc.get(job_id(q));
            if (!s) throw HttpError{404, "not_found", "no job " + job_id(q), ""};
            send(r, 200, job_json(*s, true));
          }));
  svr.Get("/v1/jobs/" + id + "/events", guarded([&svc](const Request& q, Response& r) {
            if (wants_event_stream(q)) return stream_events(svc, q, r);
            const auto after = query_int<std::int64_t>(q, "after", 0, 0, INT64_MAX);
            const auto limit = query_int<std::size_t>(q, "limit", 1000, 1, 10000);
            const std::string jid = job_id(q);
            const std::vector<Event> page = svc.events(jid, after, limit);
            // read after the page: the job's version is at least its last event's
            const std::optional<JobSnapshot> s = svc.get(jid);
            std::int64_t last = page.empty() ? 0 : page.back().version;
            if (s) last = std::max(last, s->job.version);
            send(r, 200, events_json(jid, page, last));
          }));
  svr.Get("/v1/jobs/" + id + "/profiles", guarded([&svc](const Request& q, Response& r) {
            const ResultDocument doc = svc.profiles(job_id(q));
            r.set_header("X-Chute-Provisional", doc.provisional ? "true" : "false");
            send(r, 200, doc.json);
          }));
  svr.Get("/v1/jobs/" + id + "/checkpoint", guarded([&svc](const Request& q, Response& r) {
            const std::string jid = job_id(q);
            const std::filesystem::path p = svc.checkpoint_file(jid);
            stream_file(r, p, jid + "-" + p.filename().string());
          }));
  svr.Post("/v1/jobs/" + id + "/cancel", guarded([&svc](const Request& q, Response& r) {
             const JobSnapshot s = svc.cancel(job_id(q));
             send(r, s.job.status == JobStatus::cancelled ? 200 : 202, job_json(s, false));
           }));
  svr.Post("/v1/jobs/" + id + "/resume", guarded([&svc](const Request& q, Response& r) {
             send(r, 202, job_json(svc.resume(job_id(q)), false));
           }));
  svr.Get("/v1/health", guarded([&svc](const Request&, Response& r) {
            const Metrics m = svc.metrics();
            const Health h = svc.health();
            send(r, 200,
                 json{{"status", h.degraded ? "degraded" : "ok"},
                      {"cause", h.degraded ? json(h.cause) : json(nullptr)},
                      {"version", "0.1.0"},
                      {"workers", m.workers},
                      {"busy_workers", m.busy_workers},
                      {"queued", m.queued},
                      {"checkpointing", checkpointing_available()}}
                     .dump());
          }));
  install_openapi_route(svr);
  install_dashboard_route(svr);
  svr.Get("/v1/metrics", guarded([&svc](const Request&, Response& r) {
            send(r, 200, metrics_text(svc.metrics()), "text/plain; version=0.0.4");
          }));
}

// Every route answers the methods it has, 405 with Allow to the others, and 204 with Allow to OPTIONS.
void install_method_refusals(httplib::Server& svr, bool campaigns) {
  const std::string id = "([^/]+)";
  const std::vector<Route> routes = {
      {"/v1/jobs", {"GET", "POST"}},
      {"/v1/jobs/" + id, {"GET"}},
      {"/v1/jobs/" + id + "/events", {"GET"}},
      {"/v1/jobs/" + id + "/profiles", {"GET"}},
      {"/v1/jobs/" + id + "/checkpoint", {"GET"}},
      {"/v1/jobs/" + id + "/cancel", {"POST"}},
      {"/v1/jobs/" + id + "/resume", {"POST"}},
      {"/v1/health", {"GET"}},
      {"/v1/metrics", {"GET"}},
      {"/v1/openapi.json", {"GET"}},
  };
  std::vector<Route> all = routes;
  if (campaigns) {
    const std::string c = "/v1/campaigns/" + id;
    all.insert(all.end(), {{"/v1/campaigns", {"GET", "POST"}},
                           {c, {"GET"}},
                           {c + "/table", {"GET"}},
                           {c + "/fits", {"GET"}},
                           {c + "/figures/[A-Za-z0-9_]+\\.svg", {"GET"}},
                           {c + "/events", {"GET"}},
                           {c + "/rerun", {"POST"}},
                           {c + "/cancel", {"POST"}},
                           {c + "/resume", {"POST"}}});
  }
  for (const Route& route : all) {
    std::string allow;
    for (const std::string& m : route.methods) allow += (allow.empty() ? "" : ", ") + m;
    const auto has = [&](const char* m) {
      return std::find(route.methods.begin(), route.methods.end(), m) != route.methods.end();
    };
    const auto refuse = [allow](const Request& req, Response& res) {
      res.set_header("Allow", allow);
      send_error(res, {405, "method_not_allowed", req.method + " is not allowed here; use " + allow, ""});
    };
    if (!has("GET")) svr.Get(route.pattern, refuse);
    if (!has("POST")) svr.Post(route.pattern, refuse);
    svr.Put(route.pattern, refuse);
    svr.Patch(route.pattern, refuse);
    svr.Delete(route.pattern, refuse);
    svr.Options(route.pattern, [allow](const Request&, Response& res) {
      res.set_header("Allow", allow);
      res.status = 204;
    });
  }
}

}  // namespace

void install_api(httplib::Server& svr, JobService& svc, const HttpOptions& opt) {
  // connections, deadlines and framing are the front's (http_front.hpp); this is the API
  svr.set_payload_max_length(opt.max_body);
  if (!opt.token.empty()) install_token_check(svr, opt.token);
  install_error_handlers(svr);
  if (opt.campaigns) {
    install_campaign_routes(svr, *opt.campaigns);
    install_campaign_events_route(svr, *opt.campaigns);
  }
  install_job_routes(svr, svc, opt);
  install_method_refusals(svr, opt.campaigns != nullptr);
}

}  // namespace chute::server
