#pragma once
// GET /v1/jobs/{id}/events?stream=1: the job's events as server-sent events (text/event-stream).
// Each event is one message whose id is the event's version, so a client that reconnects
// with Last-Event-ID (or ?after=) gets exactly the events it missed. Comment lines keep an
// idle stream open through proxies; the stream ends once the job is final. With ?live_ms=,
// messages "live" without id carry the running worker's fresher progress (the job document).
namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace chute::server {

class JobService;

/// True when the request asks for the stream (?stream=1); ?stream=0 or none: the JSON page.
/// Any other value is refused (400 invalid_parameter).
bool wants_event_stream(const httplib::Request& req);
/// Answers the stream for the job in req.matches[1]; refusals throw ServiceError before any byte is sent.
void stream_events(JobService& service, const httplib::Request& req, httplib::Response& res);

}  // namespace chute::server
