#pragma once
// The API's JSON documents (shapes in docs/api.md), as JSON values; `wire` gives the text
// that is sent.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/event_store.hpp"
#include "server/job_service.hpp"

namespace chute::server {

/// One job; `with_spec` adds the canonical spec (the single-job view).
nlohmann::json job_json(const JobSnapshot& s, bool with_spec);
/// A page of jobs, with the offset of the next page (null on the last one).
nlohmann::json job_page_json(const JobPage& page, std::size_t offset, std::size_t limit);
/// One event: version, position, type, time, data (an object).
nlohmann::json event_json(const Event& e);
/// A page of a job's events, each with its data as a JSON object; `last_version` is the version of the stream's last event, which
/// the page reaches only when nothing is left after it.
nlohmann::json events_json(const std::string& id, const std::vector<Event>& events, std::int64_t last_version);
/// {"error":{"code","message","field"}}; an empty field becomes null.
nlohmann::json error_json(const std::string& code, const std::string& message, const std::string& field = {});
/// A document as it goes on the wire: compact, invalid UTF-8 (from a client's text quoted in
/// a message) replaced.
std::string wire(const nlohmann::json& doc);
/// The same for a document whose members keep the order they were added in.
std::string wire(const nlohmann::ordered_json& doc);

/// A run's result document as the API serves it: with the job id, and provisional when the
/// run marks it so (its sampling period did not run to its end) or when the job has not
/// ended (`unfinished`).
struct ResultText {
  std::string text;
  bool provisional;
};
ResultText result_text(nlohmann::json doc, const std::string& id, bool unfinished);
/// Prometheus text exposition format 0.0.4.
std::string metrics_text(const Metrics& m);

}  // namespace chute::server
