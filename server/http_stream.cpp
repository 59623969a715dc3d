#include "server/http_stream.hpp"

#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "server/job_json.hpp"
#include "server/job_service.hpp"

namespace chute::server {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kBatch = 500;                  // events read from the store per write
constexpr std::chrono::milliseconds kPoll{250};      // longest wait: shutdown is noticed this fast
constexpr int kDefaultHeartbeatS = 15;               // below the usual 30-60 s proxy idle timeouts

std::int64_t parse_int(const std::string& text, const char* field, std::int64_t lo, std::int64_t hi) {
  std::int64_t v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || p != end || v < lo || v > hi) {
    throw ServiceError(ErrorKind::invalid, "invalid_parameter",
                       "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                           text.substr(0, 40) + "'",
                       field);
  }
  return v;
}

// Where one open stream stands.
struct Cursor {
  std::int64_t after = 0;  // the last version sent
  Clock::time_point last_write = Clock::now();
  Clock::time_point next_live = Clock::now();
  bool opened = false;
};

struct StreamOptions {
  std::chrono::seconds heartbeat{15};
  std::chrono::milliseconds live{0};  // between live progress messages; 0: none
};

std::string message(const Event& e) {
  return "id: " + std::to_string(e.version) + "\nevent: " + e.type + "\ndata: " + wire(event_json(e)) + "\n\n";
}

// Writes what is new since the cursor, and the end of the stream once the source is final; else
// waits a little for new events and writes a heartbeat when one is due. False: the client is gone.
bool send_next(const EventSource& src, Cursor& cursor, const StreamOptions& opt, httplib::DataSink& sink) {
  std::string out;
  if (!cursor.opened) {
    out = ": events of " + src.what + "\nretry: 1000\n\n";  // an EventSource reconnects after 1 s
    cursor.opened = true;
  }
  // the state before the events: once it is final, every event up to its version is stored
  const std::optional<EventSource::End> end = src.final_state();
  const std::vector<Event> batch = src.read(cursor.after, kBatch);
  for (const Event& e : batch) {
    out += message(e);
    cursor.after = e.version;
  }
  const bool ended = end && cursor.after >= end->version;
  if (ended) {
    nlohmann::ordered_json data = end->data;
    data["last_version"] = cursor.after;
    out += "event: end\ndata: " + wire(data) + "\n\n";
  }
  // fresher progress than the stored events; no id: not part of the log
  if (!ended && opt.live.count() > 0 && src.live && Clock::now() >= cursor.next_live) {
    const nlohmann::json live = src.live();
    if (!live.is_null()) out += "event: live\ndata: " + wire(live) + "\n\n";
    cursor.next_live = Clock::now() + opt.live;
  }
  if (!out.empty()) {
    if (!sink.write(out.data(), out.size())) return false;
    cursor.last_write = Clock::now();
  }
  if (ended) {
    sink.done();
    return true;
  }
  if (batch.size() == kBatch) return true;  // more are stored already
  const auto beat_at = cursor.last_write + opt.heartbeat;
  auto wait = std::min<Clock::duration>(kPoll, std::max<Clock::duration>(beat_at - Clock::now(), {}));
  if (opt.live.count() > 0 && src.live) {
    wait = std::min<Clock::duration>(wait, std::max<Clock::duration>(cursor.next_live - Clock::now(), {}));
  }
  src.wait(cursor.after, std::chrono::duration_cast<std::chrono::milliseconds>(wait));
  if (Clock::now() >= beat_at) {
    static constexpr char kBeat[] = ": heartbeat\n\n";
    if (!sink.write(kBeat, sizeof kBeat - 1)) return false;
    cursor.last_write = Clock::now();
  }
  return true;
}

}  // namespace

bool wants_event_stream(const httplib::Request& req) {
  return req.has_param("stream") && parse_int(req.get_param_value("stream"), "stream", 0, 1) == 1;
}

void stream_source(EventSource src, const httplib::Request& req, httplib::Response& res) {
  auto cursor = std::make_shared<Cursor>();
  // Last-Event-ID is what a reconnecting EventSource sends; it wins over the URL's ?after=
  if (req.has_header("Last-Event-ID")) {
    cursor->after = parse_int(req.get_header_value("Last-Event-ID"), "Last-Event-ID", 0, INT64_MAX);
  } else if (req.has_param("after")) {
    cursor->after = parse_int(req.get_param_value("after"), "after", 0, INT64_MAX);
  }
  StreamOptions opt;
  opt.heartbeat = std::chrono::seconds(
      req.has_param("heartbeat") ? parse_int(req.get_param_value("heartbeat"), "heartbeat", 1, 300)
                                 : kDefaultHeartbeatS);
  if (src.live && req.has_param("live_ms")) {
    const std::int64_t ms = parse_int(req.get_param_value("live_ms"), "live_ms", 0, 60000);
    opt.live = std::chrono::milliseconds(ms == 0 ? 0 : std::max<std::int64_t>(ms, 100));  // at most 10 a second
  }

  if (src.check) src.check();
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Accel-Buffering", "no");  // nginx: pass each message on at once
  auto shared = std::make_shared<EventSource>(std::move(src));
  res.set_chunked_content_provider("text/event-stream", [shared, cursor, opt](std::size_t, httplib::DataSink& sink) {
    try {
      return send_next(*shared, *cursor, opt, sink);
    } catch (const std::exception&) {
      return false;  // the store failed: close; the client resumes from its last id
    }
  });
}

void stream_events(JobService& svc, const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  if (!valid_job_id(id) || !svc.get(id)) {
    throw ServiceError(ErrorKind::not_found, "not_found", "no job '" + id.substr(0, 40) + "'");
  }
  EventSource src;
  src.what = "job " + id;
  src.read = [&svc, id](std::int64_t after, std::size_t limit) { return svc.events(id, after, limit); };
  src.final_state = [&svc, id]() -> std::optional<EventSource::End> {
    const std::optional<JobSnapshot> job = svc.get(id);
    if (!job || !is_final(job->job.status)) return std::nullopt;
    return EventSource::End{job->job.version, {{"job", id}, {"status", to_string(job->job.status)}}};
  };
  src.wait = [&svc, id](std::int64_t after, std::chrono::milliseconds timeout) {
    svc.wait_for_events(id, after, timeout);
  };
  src.live = [&svc, id]() -> nlohmann::json {
    const std::optional<JobSnapshot> job = svc.get(id);
    return job && job->live ? job_json(*job, false) : nlohmann::json();
  };
  stream_source(std::move(src), req, res);
}

}  // namespace chute::server
