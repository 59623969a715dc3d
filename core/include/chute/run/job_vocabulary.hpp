#pragma once
// The words the daemon and the client share about a job: its statuses by name, which of
// them are final, and what a job id looks like. A run's own phases and statuses, with their
// names, are in chute/run/run_events.hpp.
#include <optional>
#include <string_view>

namespace chute {

enum class JobStatus { queued, running, cancelling, cancelled, completed, jammed, not_steady, capped, failed };
inline constexpr JobStatus kJobStatuses[] = {JobStatus::queued,    JobStatus::running, JobStatus::cancelling,
                                             JobStatus::cancelled, JobStatus::completed, JobStatus::jammed,
                                             JobStatus::not_steady, JobStatus::capped, JobStatus::failed};

/// The status's name, as the HTTP API and the event log spell it.
const char* to_string(JobStatus s);
/// The status of a name to_string gives; empty for any other text.
std::optional<JobStatus> job_status_from(std::string_view name);
/// No further events change the outcome (a cancelled job can still be resumed).
bool is_final(JobStatus s);
/// A result document (profiles) was published and stays valid.
bool has_final_result(JobStatus s);
/// A job id: 16 lower-case hex digits (the start of the spec's sha256, and the stream name).
bool valid_job_id(std::string_view id);

}  // namespace chute
