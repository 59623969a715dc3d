#pragma once
// The exit codes of every chute command, local and remote: the one table. docs/api.md
// ("Exit codes") lists the same rows, `chute --help` prints them from here, and a test
// holds the two together.
namespace chute::cli {

enum Exit : int {
  kOk = 0,
  kUnexpected = 1,
  kUsage = 2,
  kBadSpec = 3,
  kIo = 4,
  kUnreachable = 5,
  kNotFound = 6,
  kConflict = 7,
  kJobFailed = 8,
  kJobCancelled = 9,
  kUnauthorized = 10,
  kNoCheckpoint = 11,
  kNoProfiles = 12,
};

struct ExitCode {
  Exit code;
  const char* meaning;
};

inline constexpr ExitCode kExitCodes[] = {
    {kOk, "success; for run, resume, watch and submit --wait: the job ended with a result"},
    {kUnexpected, "the server answered something unexpected (5xx, not JSON)"},
    {kUsage, "usage error"},
    {kBadSpec, "the spec or the request was refused (locally, or by the server: 400, 413, 415)"},
    {kIo, "a local file could not be read or written"},
    {kUnreachable, "the server could not be reached"},
    {kNotFound, "no such job (404)"},
    {kConflict, "not allowed in the job's state (409)"},
    {kJobFailed, "the job failed (run, resume, watch, submit --wait)"},
    {kJobCancelled, "the job was cancelled, or a local run was stopped by SIGINT or SIGTERM"},
    {kUnauthorized, "token missing or wrong (401)"},
    {kNoCheckpoint, "no usable checkpoint (resume DIR, inspect FILE)"},
    {kNoProfiles, "the result has no profiles or is not a chute result (profiles, plot)"},
};

}  // namespace chute::cli
