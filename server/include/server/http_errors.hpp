#pragma once
// Every route's answers and refusals (docs/api.md, "Errors"): a JSON body with its status,
// and the wrapper that turns whatever a handler throws into its JSON error.
#include <httplib.h>

#include <nlohmann/json.hpp>
#include <string>

#include "chute/spec/spec.hpp"
#include "server/event_store.hpp"
#include "server/job_json.hpp"
#include "server/job_service.hpp"

namespace chute::server {

/// A refused request: the status and the error document's fields.
struct HttpError {
  int status;
  std::string code;
  std::string message;
  std::string field;
};

inline void send(httplib::Response& res, int status, const std::string& body, const char* type = "application/json") {
  res.status = status;
  res.set_content(body, type);
}

inline void send(httplib::Response& res, int status, const nlohmann::json& doc) { send(res, status, wire(doc)); }

inline void send_error(httplib::Response& res, const HttpError& e) {
  send(res, e.status, error_json(e.code, e.message, e.field));
}

inline int status_of(ErrorKind k) {
  switch (k) {
    case ErrorKind::invalid: return 400;
    case ErrorKind::not_found: return 404;
    case ErrorKind::conflict:
    case ErrorKind::not_ready: return 409;
    case ErrorKind::unavailable: return 503;
  }
  return 500;
}

/// `f`, with every refusal it throws answered as its JSON error: an HttpError as it says, a
/// ServiceError by its kind, a failed read of the event store as 503 (each 503 with
/// Retry-After), and a SpecError as 400 with the code `invalid_input` (the field it names).
template <class F>
httplib::Server::Handler guarded(F f, const char* invalid_input = "invalid_spec") {
  return [f, invalid_input](const httplib::Request& req, httplib::Response& res) {
    try {
      f(req, res);
    } catch (const HttpError& e) {
      send_error(res, e);
    } catch (const ServiceError& e) {
      if (e.kind() == ErrorKind::unavailable) res.set_header("Retry-After", "5");
      send_error(res, {status_of(e.kind()), e.code(), e.what(), e.field()});
    } catch (const StoreError& e) {  // a read of the event store failed
      res.set_header("Retry-After", "5");
      send_error(res, {503, "store_unavailable", e.what(), ""});
    } catch (const SpecError& e) {
      send_error(res, {400, invalid_input, e.reason(), e.field()});
    }
  };
}

}  // namespace chute::server
