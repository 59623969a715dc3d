#include "server/job_json.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

namespace chute::server {

using nlohmann::json;

namespace {

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json text_or_null(const std::string& s) { return s.empty() ? json(nullptr) : json(s); }

}  // namespace

json job_json(const JobSnapshot& s, bool with_spec) {
  const Job& j = s.job;
  const ProgressState& p = j.progress;
  json spec = json::parse(j.spec_json, nullptr, false);
  const std::string base = "/v1/jobs/" + j.id;
  json out = {
      {"id", j.id},
      {"status", to_string(j.status)},
      {"name", spec.is_object() && spec.contains("name") ? spec["name"] : json(nullptr)},
      {"seed", spec.is_object() && spec.contains("seed") ? spec["seed"] : json(nullptr)},
      {"priority", j.priority},
      {"phase", p.phase},
      {"progress",
       {{"fraction", number(p.fraction)},
        {"t", number(p.t)},
        {"t_target", number(p.t_target)},
        {"step", p.step},
        {"steps_per_s", number(p.steps_per_s)},
        {"eta_s", p.eta_s >= 0 ? number(p.eta_s) : json(nullptr)},
        {"ke_per_grain", number(p.ke_per_grain)},
        {"q_star", number(p.q_star)},
        {"live", s.live}}},
      {"steady_at", j.steady_at ? number(*j.steady_at) : json(nullptr)},
      {"threads", j.threads > 0 ? json(j.threads) : json(nullptr)},
      {"starts", j.starts},
      {"resumes", j.resumes},
      {"cancel_requested", j.cancel_requested},
      {"error", text_or_null(j.error)},
      {"failure", text_or_null(j.failure)},
      {"suspended_reason", text_or_null(j.suspended_reason)},
      {"result",
       {{"available", j.result_file.has_value() || s.provisional_result},
        {"provisional", j.result_file ? j.result_provisional : s.provisional_result}}},
      {"version", j.version},
      {"timestamps",
       {{"submitted", text_or_null(j.submitted_at)},
        {"started", text_or_null(j.started_at)},
        {"finished", text_or_null(j.finished_at)},
        {"updated", text_or_null(j.updated_at)}}},
      {"links",
       {{"self", base}, {"events", base + "/events"}, {"profiles", base + "/profiles"},
        {"checkpoint", base + "/checkpoint"}}},
  };
  json cps = json::array();
  for (const CheckpointRef& c : j.checkpoints) {
    cps.push_back({{"file", c.file}, {"step", c.step}, {"t", number(c.t)}, {"checksum", c.checksum}});
  }
  out["checkpoints"] = cps;
  out["rejected_checkpoints"] = j.rejected_checkpoints;
  out["checkpoint_failures"] = j.checkpoint_failures;
  if (with_spec) out["spec"] = spec;
  return out;
}

json job_page_json(const JobPage& page, std::size_t offset, std::size_t limit) {
  json jobs = json::array();
  for (const JobSnapshot& s : page.jobs) jobs.push_back(job_json(s, false));
  const std::size_t next = offset + page.jobs.size();
  return json{{"jobs", jobs},
              {"total", page.total},
              {"offset", offset},
              {"limit", limit},
              {"next_offset", next < page.total ? json(next) : json(nullptr)}};
}

json event_json(const Event& e) {
  // the event's data is stored as text (event_store.hpp): parsed here, on its way out
  return {{"version", e.version},
          {"position", e.position},
          {"type", e.type},
          {"time", e.time},
          {"data", json::parse(e.data, nullptr, false)}};
}

json events_json(const std::string& id, const std::vector<Event>& events, std::int64_t last_version) {
  json list = json::array();
  for (const Event& e : events) list.push_back(event_json(e));
  return json{{"job", id}, {"events", list}, {"last_version", last_version}};
}

json error_json(const std::string& code, const std::string& message, const std::string& field) {
  return json{{"error", {{"code", code}, {"message", message}, {"field", text_or_null(field)}}}};
}

std::string wire(const json& doc) { return doc.dump(-1, ' ', false, json::error_handler_t::replace); }
std::string wire(const nlohmann::ordered_json& doc) { return doc.dump(-1, ' ', false, json::error_handler_t::replace); }

std::string metrics_text(const Metrics& m) {
  std::ostringstream o;
  o << "# HELP chute_jobs Jobs in the table by status.\n# TYPE chute_jobs gauge\n";
  for (const auto& [status, n] : m.jobs_by_status) o << "chute_jobs{status=\"" << status << "\"} " << n << "\n";
  o << "# HELP chute_steps_per_second Engine steps per second summed over running jobs.\n"
    << "# TYPE chute_steps_per_second gauge\nchute_steps_per_second " << m.steps_per_s << "\n"
    << "# HELP chute_events_appended_total Events appended to the store by this process.\n"
    << "# TYPE chute_events_appended_total counter\nchute_events_appended_total " << m.events_appended << "\n"
    << "# HELP chute_event_log_position Global position of the newest event.\n"
    << "# TYPE chute_event_log_position gauge\nchute_event_log_position " << m.log_position << "\n"
    << "# HELP chute_workers Worker threads, and those running a job.\n# TYPE chute_workers gauge\n"
    << "chute_workers{state=\"total\"} " << m.workers << "\n"
    << "chute_workers{state=\"busy\"} " << m.busy_workers << "\n";
  return o.str();
}

ResultText result_text(nlohmann::json doc, const std::string& id, bool unfinished) {
  doc["job"] = id;
  const bool provisional = unfinished || doc.value("provisional", true);
  doc["provisional"] = provisional;
  return {doc.dump(1), provisional};
}

}  // namespace chute::server
