#pragma once
// Files that a crash leaves either as they were or complete: write a temporary file beside
// the target, fsync it, rename it over the target, fsync the directory. The one routine
// for the checkpoint files, DIR/spec.json and the daemon's result.json.
#include <filesystem>
#include <string_view>

namespace chute {

/// `path` with ".tmp" appended: where a write of `path` is under way.
std::filesystem::path temporary_path(const std::filesystem::path& path);

/// Makes the finished temporary file `tmp` the file `path`: fsync of `tmp`, rename over
/// `path`, fsync of the directory. Throws std::runtime_error naming the step that failed.
void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path);

/// Writes `text` to `path` atomically (temporary_path, then commit_file); removes the
/// temporary file when it fails. Throws std::runtime_error.
void write_file_atomically(const std::filesystem::path& path, std::string_view text);

}  // namespace chute
