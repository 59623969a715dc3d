#include "server/sqlite_store.hpp"

#include <sqlite3.h>

#include <chrono>
#include <ctime>

namespace chute::server {

std::string utc_now_iso8601() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t secs = system_clock::to_time_t(now);
  const auto ms = duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[80];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

namespace {

// A prepared statement, reset after each use.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s_, nullptr) != SQLITE_OK) {
      throw StoreError(std::string("event store: cannot prepare statement: ") + sqlite3_errmsg(db));
    }
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, std::int64_t v) {
    check(sqlite3_bind_int64(s_, i, v));
    return *this;
  }
  Stmt& bind(int i, const std::string& v) {
    check(sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    return *this;
  }
  /// SQLITE_ROW or SQLITE_DONE; throws otherwise.
  int step() {
    const int rc = sqlite3_step(s_);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      const int ext = sqlite3_extended_errcode(db_);
      const std::string msg = sqlite3_errmsg(db_);
      sqlite3_reset(s_);
      if (ext == SQLITE_CONSTRAINT_UNIQUE) throw VersionTaken(msg);
      if ((ext & 0xff) == SQLITE_CONSTRAINT) throw ConstraintViolation(msg);
      throw StoreError("event store: " + msg);
    }
    return rc;
  }
  std::int64_t int_col(int i) { return sqlite3_column_int64(s_, i); }
  std::string text_col(int i) {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, i));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, i))) : std::string();
  }
  void reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }

  struct ConstraintViolation : StoreError {
    using StoreError::StoreError;
  };
  struct VersionTaken : StoreError {  // UNIQUE (stream, version)
    using StoreError::StoreError;
  };

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) throw StoreError(std::string("event store: bind failed: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

// Resets a statement when the scope ends, however it ends.
struct Resetter {
  Stmt& s;
  ~Resetter() { s.reset(); }
};

void exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw StoreError(std::string("event store: ") + sql + ": " + msg);
  }
}

std::int64_t pragma_int(sqlite3* db, const char* sql) {
  Stmt s(db, sql);
  return s.step() == SQLITE_ROW ? s.int_col(0) : 0;
}

std::string pragma_text(sqlite3* db, const char* sql) {
  Stmt s(db, sql);
  return s.step() == SQLITE_ROW ? s.text_col(0) : std::string();
}

std::vector<Event> collect(Stmt& s) {
  std::vector<Event> out;
  while (s.step() == SQLITE_ROW) {
    out.push_back(Event{s.int_col(0), s.text_col(1), s.int_col(2), s.text_col(3), s.text_col(4), s.text_col(5)});
  }
  return out;
}

std::int64_t as_limit(std::size_t limit) {
  return limit > static_cast<std::size_t>(INT64_MAX) ? INT64_MAX : static_cast<std::int64_t>(limit);
}

}  // namespace

struct SqliteEventStore::Statements {
  explicit Statements(sqlite3* db)
      : begin(db, "BEGIN IMMEDIATE"),
        commit(db, "COMMIT"),
        rollback(db, "ROLLBACK"),
        version(db, "SELECT COALESCE(MAX(version), 0) FROM events WHERE stream = ?1"),
        insert(db, "INSERT INTO events(stream, version, type, data, time) VALUES (?1, ?2, ?3, ?4, ?5)"),
        stream(db,
               "SELECT position, stream, version, type, data, time FROM events "
               "WHERE stream = ?1 AND version > ?2 ORDER BY version LIMIT ?3"),
        all(db,
            "SELECT position, stream, version, type, data, time FROM events "
            "WHERE position > ?1 ORDER BY position LIMIT ?2") {}
  Stmt begin, commit, rollback, version, insert, stream, all;
};

SqliteEventStore::SqliteEventStore(const std::filesystem::path& file, Durability durability) {
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(file.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw StoreError("event store: cannot open " + file.string() + ": " + msg);
  }
  try {
    sqlite3_busy_timeout(db_, 10000);
    if (pragma_text(db_, "PRAGMA journal_mode = WAL") != "wal") {
      throw StoreError("event store: " + file.string() + " cannot use WAL mode");
    }
    exec(db_, durability == Durability::full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
    const std::int64_t found = pragma_int(db_, "PRAGMA user_version");
    if (found == 0) {
      exec(db_, "BEGIN IMMEDIATE");
      if (pragma_int(db_, "PRAGMA user_version") == 0) {
        exec(db_,
             "CREATE TABLE IF NOT EXISTS events("
             " position INTEGER PRIMARY KEY,"
             " stream TEXT NOT NULL,"
             " version INTEGER NOT NULL CHECK (version >= 1),"
             " type TEXT NOT NULL,"
             " data TEXT NOT NULL CHECK (json_valid(data)),"
             " time TEXT NOT NULL,"
             " UNIQUE (stream, version))");
        exec(db_, "PRAGMA user_version = 1");
      }
      exec(db_, "COMMIT");
    } else if (found != kSchemaVersion) {
      throw StoreError("event store: " + file.string() + " has schema version " + std::to_string(found) +
                       "; this build reads version " + std::to_string(kSchemaVersion));
    }
    st_ = std::make_unique<Statements>(db_);
  } catch (...) {
    st_.reset();
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

SqliteEventStore::~SqliteEventStore() {
  st_.reset();
  sqlite3_close(db_);
}

std::int64_t SqliteEventStore::version_locked(const std::string& stream) {
  Resetter r{st_->version};
  st_->version.bind(1, stream);
  return st_->version.step() == SQLITE_ROW ? st_->version.int_col(0) : 0;
}

std::vector<Event> SqliteEventStore::append(const std::string& stream, std::int64_t expected_version,
                                            const std::vector<NewEvent>& events) {
  if (events.empty()) throw StoreError("event store: append of no events to " + stream);
  std::lock_guard lock(mu_);
  {
    Resetter r{st_->begin};
    st_->begin.step();
  }
  try {
    const std::int64_t actual = version_locked(stream);
    if (actual != expected_version) throw VersionConflict(stream, expected_version, actual);
    const std::string now = utc_now_iso8601();
    std::vector<Event> stored;
    stored.reserve(events.size());
    std::int64_t v = actual;
    for (const NewEvent& e : events) {
      Resetter r{st_->insert};
      st_->insert.bind(1, stream).bind(2, ++v).bind(3, e.type).bind(4, e.data).bind(5, now);
      try {
        st_->insert.step();
        stored.push_back(Event{sqlite3_last_insert_rowid(db_), stream, v, e.type, e.data, now});
      } catch (const Stmt::ConstraintViolation& cv) {
        throw StoreError(std::string("event store: rejected event '") + e.type + "': " + cv.what());
      }
    }
    Resetter r{st_->commit};
    st_->commit.step();
    return stored;
  } catch (...) {
    {
      Resetter r{st_->rollback};
      try {
        st_->rollback.step();
      } catch (const StoreError&) {
        // a failed COMMIT may already have rolled back
      }
    }
    try {
      throw;
    } catch (const Stmt::VersionTaken&) {
      // another connection wrote the version between our read and our insert
      throw VersionConflict(stream, expected_version, version_locked(stream));
    }
  }
}

std::vector<Event> SqliteEventStore::read_stream(const std::string& stream, std::int64_t after_version,
                                                 std::size_t limit) {
  std::lock_guard lock(mu_);
  Resetter r{st_->stream};
  st_->stream.bind(1, stream).bind(2, after_version).bind(3, as_limit(limit));
  return collect(st_->stream);
}

std::vector<Event> SqliteEventStore::read_all(std::int64_t after_position, std::size_t limit) {
  std::lock_guard lock(mu_);
  Resetter r{st_->all};
  st_->all.bind(1, after_position).bind(2, as_limit(limit));
  return collect(st_->all);
}

std::int64_t SqliteEventStore::stream_version(const std::string& stream) {
  std::lock_guard lock(mu_);
  return version_locked(stream);
}

}  // namespace chute::server
