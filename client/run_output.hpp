#pragma once
// What `chute run` and `chute resume` share: reading input files, writing the result
// document and printing the closing summary.
#include <string>

#include "chute/run.hpp"

namespace chute::cli {

/// The whole file as text; false when it cannot be read.
bool read_text_file(const std::string& path, std::string& out);

/// Writes the result JSON of `run` to out_path and prints a short summary on stdout.
/// Returns 0, or 4 (and says so on stderr, prefixed by `command`) when the file cannot be written.
int write_result(const char* command, const Run& run, Status status, const std::string& out_path);

}  // namespace chute::cli
