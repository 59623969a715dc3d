// The event store contract, run against every implementation (memory and SQLite), then
// the SQLite file's own failure modes.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "server/memory_store.hpp"
#include "server/sqlite_store.hpp"
#include "server/test_util.hpp"

using namespace chute::server;
using nlohmann::json;

namespace {

struct StoreKind {
  std::string name;
  /// A connection to the store in `dir`; `shared`: every connection is the same object.
  std::function<std::shared_ptr<EventStore>(const std::filesystem::path& dir)> open;
  bool shared;
};

void PrintTo(const StoreKind& k, std::ostream* os) { *os << k.name; }

class EventStoreContract : public ::testing::TestWithParam<StoreKind> {
 protected:
  void SetUp() override { store_ = GetParam().open(dir_.path()); }
  std::shared_ptr<EventStore> connect() { return GetParam().shared ? store_ : GetParam().open(dir_.path()); }
  EventStore& store() { return *store_; }

  chute::test::TempDir dir_;
  std::shared_ptr<EventStore> store_;
};

NewEvent note(int k) { return NewEvent{"note", json{{"k", k}}.dump()}; }

}  // namespace

TEST_P(EventStoreContract, AppendsNumberVersionsFromOneAndPositionsInOrder) {
  const auto a = store().append("a", 0, {note(1), note(2)});
  const auto b = store().append("b", 0, {note(3)});
  const auto a2 = store().append("a", 2, {note(4)});
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].version, 1);
  EXPECT_EQ(a[1].version, 2);
  EXPECT_EQ(b[0].version, 1);
  EXPECT_EQ(a2[0].version, 3);
  EXPECT_LT(a[0].position, a[1].position);
  EXPECT_LT(a[1].position, b[0].position);
  EXPECT_LT(b[0].position, a2[0].position);
  EXPECT_EQ(store().stream_version("a"), 3);
  EXPECT_EQ(store().stream_version("nobody"), 0);
  EXPECT_FALSE(a[0].time.empty());
}

TEST_P(EventStoreContract, ReturnsEventsExactlyAsLaterReadBack) {
  const auto stored = store().append("a", 0, {note(1), note(2)});
  EXPECT_EQ(store().read_stream("a"), stored);
  EXPECT_EQ(store().read_all(), stored);
}

TEST_P(EventStoreContract, AppendAtAWrongVersionConflictsAndWritesNothing) {
  store().append("a", 0, {note(1)});
  try {
    store().append("a", 0, {note(2), note(3)});
    FAIL() << "appending at version 0 to a stream at version 1 succeeded";
  } catch (const VersionConflict& c) {
    EXPECT_EQ(c.expected(), 0);
    EXPECT_EQ(c.actual(), 1);
  }
  EXPECT_THROW(store().append("a", 5, {note(4)}), VersionConflict);
  EXPECT_THROW(store().append("new", 1, {note(5)}), VersionConflict);
  EXPECT_EQ(store().read_all().size(), 1u);
  EXPECT_EQ(store().stream_version("new"), 0);
}

TEST_P(EventStoreContract, ReadsAfterAVersionOrPositionWithALimit) {
  for (int k = 0; k < 5; ++k) store().append("a", k, {note(k)});
  store().append("b", 0, {note(9)});
  const auto tail = store().read_stream("a", 3);
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_EQ(tail[0].version, 4);
  EXPECT_EQ(store().read_stream("a", 0, 2).size(), 2u);
  const auto all = store().read_all();
  ASSERT_EQ(all.size(), 6u);
  const auto after = store().read_all(all[3].position, 10);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].position, all[4].position);
  EXPECT_TRUE(store().read_stream("none").empty());
}

TEST_P(EventStoreContract, RefusesDataThatIsNotJsonAndKeepsTheStreamUnchanged) {
  store().append("a", 0, {note(1)});
  EXPECT_THROW(store().append("a", 1, {note(2), NewEvent{"bad", "{not json"}}), StoreError);
  EXPECT_EQ(store().stream_version("a"), 1);
  EXPECT_THROW(store().append("a", 1, {}), StoreError);
}

// 8 threads, each with its own connection, append 25 events each to 4 shared streams,
// retrying on conflicts: no event lost or doubled, every stream's versions contiguous.
TEST_P(EventStoreContract, ConcurrentAppendsKeepEveryStreamContiguous) {
  constexpr int kThreads = 8, kEach = 25, kStreams = 4;
  std::atomic<int> conflicts{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      std::shared_ptr<EventStore> conn = connect();
      for (int k = 0; k < kEach; ++k) {
        std::string stream = "s";
        stream += std::to_string((t + k) % kStreams);
        for (;;) {
          const std::int64_t v = conn->stream_version(stream);
          try {
            conn->append(stream, v, {NewEvent{"note", json{{"t", t}, {"k", k}}.dump()}});
            break;
          } catch (const VersionConflict&) {
            ++conflicts;
          }
        }
      }
    });
  }
  for (auto& th : threads) th.join();

  const auto all = store().read_all();
  ASSERT_EQ(all.size(), static_cast<std::size_t>(kThreads * kEach));
  std::map<std::string, std::int64_t> last;
  std::set<std::pair<int, int>> seen;
  std::int64_t position = 0;
  for (const Event& e : all) {
    EXPECT_GT(e.position, position);
    position = e.position;
    EXPECT_EQ(e.version, ++last[e.stream]) << e.stream;
    const json d = json::parse(e.data);
    EXPECT_TRUE(seen.emplace(d["t"].get<int>(), d["k"].get<int>()).second);
  }
  EXPECT_EQ(last.size(), static_cast<std::size_t>(kStreams));
  ::testing::Test::RecordProperty("conflicts_retried", conflicts.load());
}

INSTANTIATE_TEST_SUITE_P(
    Stores, EventStoreContract,
    ::testing::Values(
        StoreKind{"memory",
                  [](const std::filesystem::path&) { return std::make_shared<MemoryEventStore>(); }, true},
        StoreKind{"sqlite",
                  [](const std::filesystem::path& dir) {
                    return std::make_shared<SqliteEventStore>(dir / "events.sqlite", Durability::normal);
                  },
                  false}),
    [](const ::testing::TestParamInfo<StoreKind>& info) { return info.param.name; });

// ---- the SQLite file -----------------------------------------------------------------

TEST(SqliteEventStore, KeepsEventsAcrossReopening) {
  chute::test::TempDir dir;
  std::vector<Event> written;
  {
    SqliteEventStore s(dir.path() / "e.sqlite");
    written = s.append("a", 0, {note(1), note(2)});
  }
  SqliteEventStore s(dir.path() / "e.sqlite");
  EXPECT_EQ(s.read_all(), written);
  EXPECT_EQ(s.append("a", 2, {note(3)})[0].version, 3);
}

TEST(SqliteEventStore, RunsInWalMode) {
  chute::test::TempDir dir;
  {
    SqliteEventStore s(dir.path() / "e.sqlite");
    s.append("a", 0, {note(1)});
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "e.sqlite-wal"));
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path() / "e.sqlite").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(SqliteEventStore, RefusesADatabaseOfAnotherSchemaVersion) {
  chute::test::TempDir dir;
  const auto file = dir.path() / "e.sqlite";
  { SqliteEventStore s(file); }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version = 2", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  try {
    SqliteEventStore s(file);
    FAIL() << "opened a schema-2 database";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 2"), std::string::npos) << e.what();
  }
}

TEST(SqliteEventStore, RefusesAFileThatIsNotADatabase) {
  chute::test::TempDir dir;
  const auto file = dir.path() / "e.sqlite";
  std::ofstream(file) << std::string(4096, 'x');
  EXPECT_THROW(SqliteEventStore s(file), StoreError);
}

// Sequential single-event appends, each its own transaction: all land, in order. The
// rates are recorded (appends_per_s_full, appends_per_s_normal) for the notes.
TEST(SqliteEventStore, SequentialAppendsAllLandAndTheRateIsRecorded) {
  chute::test::TempDir dir;
  constexpr int kAppends = 300;
  for (Durability d : {Durability::full, Durability::normal}) {
    const bool full = d == Durability::full;
    SqliteEventStore s(dir.path() / (full ? "full.sqlite" : "normal.sqlite"), d);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kAppends; ++k) s.append("a", k, {note(k)});
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(s.stream_version("a"), kAppends);
    ::testing::Test::RecordProperty(full ? "appends_per_s_full" : "appends_per_s_normal",
                                    std::to_string(static_cast<long>(kAppends / secs)));
  }
}
