#pragma once
// GET /v1/jobs/{id}/events?stream=1: the job's events as server-sent events (text/event-stream).
// Each event is one message whose id is the event's version, so a client that reconnects
// with Last-Event-ID (or ?after=) gets exactly the events it missed. Comment lines keep an
// idle stream open through proxies; the stream ends once the job is final. With ?live_ms=,
// messages "live" without id carry the running worker's fresher progress (the job document).
#include <chrono>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "server/event_store.hpp"

namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace chute::server {

class JobService;

/// What a stream of stored events follows: a job's stream, or a campaign's.
struct EventSource {
  struct End {
    std::int64_t version = 0;      ///< the stream's version once final
    nlohmann::ordered_json data;   ///< the end message's data but last_version, which follows these members
  };
  std::string what;  ///< "job <id>": the opening comment
  /// Called once the parameters are valid, before anything is sent: throws ServiceError to refuse.
  std::function<void()> check;
  std::function<std::vector<Event>(std::int64_t after, std::size_t limit)> read;
  /// Read before the events: set once the source is final (nothing will be appended after version).
  std::function<std::optional<End>()> final_state;
  /// Returns when an event after `after` is stored or the timeout has passed.
  std::function<void(std::int64_t after, std::chrono::milliseconds timeout)> wait;
  /// The `live` message's data (null: none now); unset: ?live_ms= is ignored.
  std::function<nlohmann::json()> live;
};

/// True when the request asks for the stream (?stream=1); ?stream=0 or none: the JSON page.
/// Any other value is refused (400 invalid_parameter).
bool wants_event_stream(const httplib::Request& req);
/// Answers the stream for the job in req.matches[1]; refusals throw ServiceError before any byte is sent.
void stream_events(JobService& service, const httplib::Request& req, httplib::Response& res);
/// Answers the stream of `source` (Last-Event-ID or ?after=, ?heartbeat=, ?live_ms=); refusals
/// of those parameters throw ServiceError before any byte is sent.
void stream_source(EventSource source, const httplib::Request& req, httplib::Response& res);

}  // namespace chute::server
