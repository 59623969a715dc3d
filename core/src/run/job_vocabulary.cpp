#include "chute/run/job_vocabulary.hpp"

#include <algorithm>
#include <cstddef>
#include <iterator>

namespace chute {

namespace {
// in the order of the enumerators
constexpr const char* kNames[] = {"queued",    "running",    "cancelling", "cancelled", "completed",
                                  "jammed",    "not_steady", "capped",     "failed"};
static_assert(std::size(kNames) == std::size(kJobStatuses));
}  // namespace

const char* to_string(JobStatus s) { return kNames[static_cast<std::size_t>(s)]; }

std::optional<JobStatus> job_status_from(std::string_view name) {
  for (JobStatus s : kJobStatuses) {
    if (name == to_string(s)) return s;
  }
  return std::nullopt;
}

bool has_final_result(JobStatus s) {
  return s == JobStatus::completed || s == JobStatus::jammed || s == JobStatus::not_steady ||
         s == JobStatus::capped;
}

bool is_final(JobStatus s) { return has_final_result(s) || s == JobStatus::failed || s == JobStatus::cancelled; }

bool valid_job_id(std::string_view id) {
  return id.size() == 16 &&
         std::all_of(id.begin(), id.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

}  // namespace chute
