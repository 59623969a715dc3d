#pragma once
// Append-only event store behind an interface: one stream per job, versions 1, 2, 3, ...
// within a stream, and one global position (strictly increasing, possibly with gaps) over
// all streams. Appends are atomic and conditional on the stream's current version, so
// several writers (threads, or daemons sharing one database) can never interleave a
// stream. The event types and the data each one carries are listed in events.hpp.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace chute::server {

/// An event to append: its type and its data, a JSON object as text.
struct NewEvent {
  std::string type;
  std::string data;
};

/// An event as stored.
struct Event {
  std::int64_t position = 0;  ///< global order over all streams, > 0
  std::string stream;         ///< the job id
  std::int64_t version = 0;   ///< 1, 2, 3, ... within the stream
  std::string type;
  std::string data;           ///< JSON object text
  std::string time;           ///< UTC, ISO 8601 with milliseconds, set by the store
  bool operator==(const Event&) const = default;
};

/// The stream was not at the version the writer expected; nothing was appended.
class VersionConflict : public std::runtime_error {
 public:
  VersionConflict(const std::string& stream, std::int64_t expected, std::int64_t actual)
      : std::runtime_error("stream " + stream + " is at version " + std::to_string(actual) + ", expected " +
                           std::to_string(expected)),
        expected_(expected),
        actual_(actual) {}
  std::int64_t expected() const { return expected_; }
  std::int64_t actual() const { return actual_; }

 private:
  std::int64_t expected_;
  std::int64_t actual_;
};

/// The store could not be read or written (I/O error, corrupt or foreign database).
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class EventStore {
 public:
  static constexpr std::size_t kNoLimit = std::numeric_limits<std::size_t>::max();

  virtual ~EventStore() = default;
  /// Appends `events` (at least one) iff `stream` is at `expected_version` (0: the stream
  /// does not exist yet). All or nothing. Returns the events as stored (position, version, time).
  virtual std::vector<Event> append(const std::string& stream, std::int64_t expected_version,
                                    const std::vector<NewEvent>& events) = 0;
  /// The stream's events with version > after_version, oldest first.
  virtual std::vector<Event> read_stream(const std::string& stream, std::int64_t after_version = 0,
                                         std::size_t limit = kNoLimit) = 0;
  /// All events with position > after_position, in position order.
  virtual std::vector<Event> read_all(std::int64_t after_position = 0, std::size_t limit = kNoLimit) = 0;
  /// The stream's current version (0 when it does not exist).
  virtual std::int64_t stream_version(const std::string& stream) = 0;
};

/// Now, as the stores stamp events: UTC, "2026-12-14T17:47:03.123Z".
std::string utc_now_iso8601();

}  // namespace chute::server
