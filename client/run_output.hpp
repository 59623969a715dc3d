#pragma once
// What `chute run` and `chute resume` share: reading input files, the result file's name
// and the check that it can be written, writing the result document and printing the
// closing summary.
#include <string>

#include "chute/run/run.hpp"

namespace chute::cli {

/// The whole file as text; false (with errno set, EISDIR for a directory) when it cannot be read.
bool read_text_file(const std::string& path, std::string& out);

/// `name` made safe as a file name in the current directory: every character but letters,
/// digits, '-', '_' and a '.' that does not lead becomes '_' (no '/', no "..", no hidden file).
std::string file_stem(const std::string& name);

/// Why a result cannot be written to `path` (no such directory, a directory, no permission);
/// empty when it can. Checked before a run, so that its result is not lost at the end.
std::string unwritable(const std::string& path);

/// Writes the result JSON of `run` to out_path and prints a short summary on stdout.
/// Returns the exit code (exit_codes.hpp): kOk for a result, kJobFailed for a failed run,
/// kJobCancelled for one stopped by a signal, kIo (said on stderr, prefixed by `command`)
/// when the file cannot be written.
int write_result(const char* command, const Run& run, Status status, const std::string& out_path);

}  // namespace chute::cli
