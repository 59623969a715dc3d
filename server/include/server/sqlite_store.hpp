#pragma once
// The embedded event store: one SQLite database in WAL mode.
//
// Layout (schema version 1, PRAGMA user_version = 1):
//   events(position INTEGER PRIMARY KEY,   -- global order
//          stream   TEXT    NOT NULL,      -- job id
//          version  INTEGER NOT NULL,      -- 1, 2, 3, ... per stream
//          type     TEXT    NOT NULL,
//          data     TEXT    NOT NULL CHECK (json_valid(data)),
//          time     TEXT    NOT NULL,      -- UTC ISO 8601
//          UNIQUE (stream, version))
// An append is one BEGIN IMMEDIATE transaction: read the stream's version, compare, insert.
// Several connections (threads or processes) may share the file; SQLite's write lock
// orders them and the UNIQUE constraint backs up the version check.
#include <filesystem>
#include <memory>
#include <mutex>

#include "server/event_store.hpp"

struct sqlite3;

namespace chute::server {

enum class Durability {
  full,    ///< fsync at every commit: an acknowledged event survives a power cut
  normal,  ///< fsync at WAL checkpoints only: survives a crash of the daemon, not of the machine
};

class SqliteEventStore : public EventStore {
 public:
  /// Opens or creates the database; throws StoreError for an unreadable file or a
  /// database written by another schema version.
  explicit SqliteEventStore(const std::filesystem::path& file, Durability durability = Durability::full);
  ~SqliteEventStore() override;
  SqliteEventStore(const SqliteEventStore&) = delete;
  SqliteEventStore& operator=(const SqliteEventStore&) = delete;

  std::vector<Event> append(const std::string& stream, std::int64_t expected_version,
                            const std::vector<NewEvent>& events) override;
  std::vector<Event> read_stream(const std::string& stream, std::int64_t after_version = 0,
                                 std::size_t limit = kNoLimit) override;
  std::vector<Event> read_all(std::int64_t after_position = 0, std::size_t limit = kNoLimit) override;
  std::int64_t stream_version(const std::string& stream) override;

  static constexpr int kSchemaVersion = 1;

 private:
  struct Statements;
  std::int64_t version_locked(const std::string& stream);

  std::mutex mu_;  // one connection, used by one thread at a time
  sqlite3* db_ = nullptr;
  std::unique_ptr<Statements> st_;
};

}  // namespace chute::server
