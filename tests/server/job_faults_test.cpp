// The job service under failing infrastructure: an event store that cannot write (a seam
// in front of SQLite, and a real full tmpfs where this machine lets us mount one), a job
// directory that cannot be written, and checkpoints that fail verification at a resume.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#include <httplib.h>

#include <nlohmann/json.hpp>

#include "server/events.hpp"
#include "server/http_api.hpp"
#include "server/job_service.hpp"
#include "server/sqlite_store.hpp"
#include "server/job_specs.hpp"
#include "server/test_util.hpp"

using namespace chute::server;
namespace fs = std::filesystem;

namespace {

using chute::test::endless;
using chute::test::tiny;

bool wait_for(const std::function<bool()>& done) { return chute::test::wait_for(done, 60); }
bool wait_for(const std::function<bool()>& done, double seconds) { return chute::test::wait_for(done, seconds); }

// Makes a job directory unusable, for root too: the directory moves aside and a regular
// file takes its place, so every write into it fails (ENOTDIR). mend() puts it back.
class BrokenDirectory {
 public:
  BrokenDirectory(fs::path dir, fs::path aside) : dir_(std::move(dir)), aside_(std::move(aside)) {
    fs::rename(dir_, aside_);
    std::ofstream(dir_) << "in the way";
  }
  void mend() {
    fs::remove(dir_);
    fs::rename(aside_, dir_);
  }

 private:
  fs::path dir_, aside_;
};

// The seam: an event store whose writes fail, as SQLite's do on a full disk, while `full` is set.
class FillableStore : public EventStore {
 public:
  explicit FillableStore(EventStore& inner) : inner_(inner) {}
  std::atomic<bool> full{false};
  std::atomic<int> refused{0};

  std::vector<Event> append(const std::string& stream, std::int64_t expected_version,
                            const std::vector<NewEvent>& events) override {
    if (full) {
      ++refused;
      throw StoreError("event store: database or disk is full");
    }
    return inner_.append(stream, expected_version, events);
  }
  std::vector<Event> read_stream(const std::string& s, std::int64_t after, std::size_t limit) override {
    return inner_.read_stream(s, after, limit);
  }
  std::vector<Event> read_all(std::int64_t after, std::size_t limit) override { return inner_.read_all(after, limit); }
  std::int64_t stream_version(const std::string& s) override { return inner_.stream_version(s); }

 private:
  EventStore& inner_;
};

ServiceOptions fast_retries(const fs::path& dir, int workers) {
  ServiceOptions o;
  o.data_dir = dir;
  o.workers = workers;
  o.progress_event_s = 0.05;
  o.retry_backoff_s = 0.05;
  o.retry_backoff_max_s = 0.2;
  return o;
}

std::size_t count(EventStore& store, const std::string& id, const std::string& type) {
  std::size_t n = 0;
  for (const Event& e : store.read_stream(id)) n += e.type == type;
  return n;
}

JobStatus status_of(JobService& s, const std::string& id) { return s.get(id)->job.status; }

// A job service on a fresh data folder, with its event store there, one worker and fast
// retries (options changed by `tune` first), started. Tests name its parts with
// references, not a structured binding: clang 14 cannot capture one in a lambda.
struct ServiceOnDisk {
  chute::test::TempDir dir;
  SqliteEventStore store;
  JobService svc;
  explicit ServiceOnDisk(const std::function<void(ServiceOptions&)>& tune = nullptr)
      : store(dir.path() / "events.sqlite", Durability::normal), svc(store, options(dir.path(), tune)) {
    svc.start();
  }
  static ServiceOptions options(const fs::path& dir, const std::function<void(ServiceOptions&)>& tune) {
    ServiceOptions o = fast_retries(dir, 1);
    if (tune) tune(o);
    return o;
  }
};

// The job id a spec gets, learnt from a service that runs nothing.
std::string id_of(const chute::Spec& spec, EventStore& store, const fs::path& dir) {
  JobService queue_only(store, fast_retries(dir, 0));
  queue_only.start();
  return queue_only.submit(spec, 0).job.job.id;
}

std::set<std::string> checkpoints_on_disk(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("ckpt-", 0) == 0 && n.size() > 3 && n.compare(n.size() - 3, 3, ".h5") == 0) out.insert(n);
  }
  return out;
}

std::vector<std::string> set_aside_files(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".rejected") != std::string::npos) out.push_back(n);
  }
  return out;
}

}  // namespace

// Item: a full disk must not stall the queue silently. While the store refuses writes a
// submission is refused as unavailable (503) and stores nothing, health says degraded with
// the cause, no queued job leaves the queue, the running job stops; once the store writes
// again every job runs without a restart, and each failure was logged with its job id.
TEST(JobFaults, AStoreThatCannotWriteDegradesHealthAndTheQueueDrainsWhenItCanAgain) {
  chute::test::TempDir dir;
  SqliteEventStore sqlite(dir.path() / "events.sqlite", Durability::normal);
  FillableStore store(sqlite);
  JobService svc(store, fast_retries(dir.path(), 1));
  svc.start();
  const std::string long_id = svc.submit(endless(1), 0).job.job.id;
  ASSERT_TRUE(wait_for([&] { return svc.get(long_id)->job.progress.step > 0; }));
  std::vector<std::string> queued;
  for (std::uint64_t seed = 2; seed <= 4; ++seed) queued.push_back(svc.submit(tiny(seed), 1).job.job.id);
  EXPECT_FALSE(svc.health().degraded);

  testing::internal::CaptureStderr();
  store.full = true;
  try {
    svc.submit(tiny(9), 0);
    ADD_FAILURE() << "a submission the store could not keep was accepted";
  } catch (const ServiceError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::unavailable);
    EXPECT_EQ(e.code(), "store_unavailable");
  }
  const Health h = svc.health();
  EXPECT_TRUE(h.degraded);
  EXPECT_NE(h.cause.find("full"), std::string::npos) << h.cause;
  ASSERT_TRUE(wait_for([&] { return store.refused.load() >= 5; }));  // the running job tried and stopped
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (const std::string& id : queued) {
    EXPECT_EQ(status_of(svc, id), JobStatus::queued);
    EXPECT_EQ(sqlite.stream_version(id), 1);  // nothing but its submission
  }
  EXPECT_TRUE(svc.health().degraded);

  store.full = false;
  for (const std::string& id : queued) {
    EXPECT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::capped; })) << id;
  }
  ASSERT_TRUE(wait_for([&] {
    const Job j = svc.get(long_id)->job;
    return j.status == JobStatus::running && j.resumes >= 1;
  }));
  EXPECT_FALSE(svc.health().degraded) << svc.health().cause;
  EXPECT_EQ(count(sqlite, long_id, ev::kSuspended), 1u);
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("job " + long_id), std::string::npos) << log;
  EXPECT_NE(log.find("full"), std::string::npos) << log;
  svc.cancel(long_id);
  EXPECT_TRUE(wait_for([&] { return status_of(svc, long_id) == JobStatus::cancelled; }));
}

// Over HTTP: a POST (or cancel) the store cannot keep answers 503 with Retry-After, never
// 500, and /v1/health says degraded with the cause until a write succeeds again.
TEST(JobFaults, ARequestTheStoreCannotKeepAnswers503WithRetryAfterAndHealthSaysDegraded) {
  using nlohmann::json;
  chute::test::TempDir dir;
  SqliteEventStore sqlite(dir.path() / "events.sqlite", Durability::normal);
  FillableStore store(sqlite);
  JobService svc(store, fast_retries(dir.path(), 0));
  svc.start();
  httplib::Server http;
  install_api(http, svc, HttpOptions{});
  const int port = http.bind_to_any_port("127.0.0.1");
  ASSERT_GT(port, 0);
  std::thread server([&] { http.listen_after_bind(); });
  struct Stop {
    httplib::Server& h;
    std::thread& t;
    ~Stop() {
      h.stop();
      t.join();
    }
  } stop{http, server};
  httplib::Client c("127.0.0.1", port);
  const auto health = [&] { return json::parse(c.Get("/v1/health")->body); };
  EXPECT_EQ(health()["status"], "ok");
  EXPECT_TRUE(health()["cause"].is_null());
  auto first = c.Post("/v1/jobs", chute::spec_to_json(tiny(3)), "application/json");
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 201);
  const std::string id = json::parse(first->body)["id"];

  testing::internal::CaptureStderr();
  store.full = true;
  auto refused = c.Post("/v1/jobs", chute::spec_to_json(tiny(4)), "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 503) << refused->body;
  EXPECT_EQ(refused->get_header_value("Retry-After"), "5");
  EXPECT_EQ(json::parse(refused->body)["error"]["code"], "store_unavailable");
  auto cancel = c.Post("/v1/jobs/" + id + "/cancel", "", "application/json");
  ASSERT_TRUE(cancel);
  EXPECT_EQ(cancel->status, 503) << cancel->body;
  const json degraded = health();
  EXPECT_EQ(degraded["status"], "degraded");
  EXPECT_NE(degraded["cause"].get<std::string>().find("full"), std::string::npos) << degraded.dump();
  EXPECT_EQ(json::parse(c.Get("/v1/jobs/" + id)->body)["status"], "queued");
  store.full = false;
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("job " + id), std::string::npos) << log;
  auto again = c.Post("/v1/jobs", chute::spec_to_json(tiny(4)), "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 201);
  EXPECT_EQ(health()["status"], "ok");
}

// The same with the real thing: the data directory on a 4 MB tmpfs, filled to the last
// byte. Needs mount (root, outside most containers); skipped with a message elsewhere.
TEST(JobFaults, OnAFullTmpfsSubmissionsAreRefusedAsUnavailableAndJobsRunOnceSpaceReturns) {
  chute::test::TempDir base;
  const fs::path mnt = base.path() / "small";
  fs::create_directories(mnt);
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=4m") != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs here (" << std::strerror(errno)
                 << "); the store seam test above covers the same behaviour";
  }
  struct Unmount {
    fs::path p;
    ~Unmount() { ::umount2(p.c_str(), MNT_DETACH); }
  } unmount{mnt};
  testing::internal::CaptureStderr();
  std::vector<std::string> accepted;
  {
    SqliteEventStore store(mnt / "events.sqlite", Durability::normal);
    ServiceOptions o = fast_retries(mnt, 1);
    o.infra_retries = 1000;  // retried until space returns
    JobService svc(store, o);
    svc.start();
    accepted.push_back(svc.submit(tiny(1), 0).job.job.id);
    ASSERT_TRUE(wait_for([&] { return status_of(svc, accepted[0]) == JobStatus::capped; }));
    {
      std::ofstream filler(mnt / "filler", std::ios::binary);
      const std::string block(64 * 1024, 'x');
      while (filler.write(block.data(), static_cast<std::streamsize>(block.size()))) {
      }
    }
    bool refused = false;
    for (std::uint64_t seed = 2; seed < 400 && !refused; ++seed) {
      try {
        accepted.push_back(svc.submit(tiny(seed), 0).job.job.id);
      } catch (const ServiceError& e) {
        EXPECT_EQ(e.kind(), ErrorKind::unavailable);
        EXPECT_EQ(e.code(), "store_unavailable");
        refused = true;
      }
    }
    ASSERT_TRUE(refused) << "a full tmpfs took 400 submissions";
    EXPECT_TRUE(svc.health().degraded);
    fs::remove(mnt / "filler");
    accepted.push_back(svc.submit(tiny(1000), 0).job.job.id);
    for (const std::string& id : accepted) {
      EXPECT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::capped; }, 180)) << id;
    }
    EXPECT_FALSE(svc.health().degraded) << svc.health().cause;
  }
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("job "), std::string::npos) << log;
}

// Item: a passing filesystem error must not fail a job for good. With its directory
// unusable the job is retried with a backoff a bounded number of times, then fails with
// cause "infrastructure"; once the directory works again POST /resume runs it to its end.
TEST(JobFaults, AnUnwritableJobDirectoryIsRetriedThenLeavesTheJobResumable) {
  chute::test::TempDir dir;
  SqliteEventStore store(dir.path() / "events.sqlite", Durability::normal);
  const std::string id = id_of(tiny(5), store, dir.path());
  // a file where the job's directory belongs: every write into it fails, root or not
  fs::create_directories(dir.path() / "jobs");
  std::ofstream(dir.path() / "jobs" / id) << "in the way";
  ServiceOptions o = fast_retries(dir.path(), 1);
  o.infra_retries = 2;
  JobService svc(store, o);
  testing::internal::CaptureStderr();
  svc.start();
  ASSERT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::failed; }));
  const std::string log = testing::internal::GetCapturedStderr();
  const Job failed = svc.get(id)->job;
  EXPECT_EQ(failed.failure, "infrastructure");
  EXPECT_NE(failed.error.find("infrastructure"), std::string::npos) << failed.error;
  EXPECT_NE(log.find("job " + id), std::string::npos) << log;
  // it was tried 1 + 2 times, never started (its directory never opened)
  EXPECT_EQ(count(store, id, ev::kStarted), 0u);
  EXPECT_EQ(count(store, id, ev::kFailed), 1u);
  EXPECT_NE(log.find("retry 2 of 2"), std::string::npos) << log;
  // the same spec again is the same (failed) job
  EXPECT_FALSE(svc.submit(tiny(5), 0).created);

  fs::remove(dir.path() / "jobs" / id);
  EXPECT_EQ(svc.resume(id).job.status, JobStatus::queued);
  ASSERT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::capped; }));
  EXPECT_EQ(svc.get(id)->job.failure, "");
  EXPECT_EQ(svc.get(id)->job.error, "");
  EXPECT_FALSE(svc.profiles(id).json.empty());
}

// Item: a failure of the run itself (here a spec that cannot run: its directory holds
// another spec's checkpoints) is not retried, and a job whose directory breaks while it
// runs is suspended and continues from its checkpoint once the directory works again.
// The run itself goes on while its checkpoints fail (health says degraded); it is
// suspended when it reaches its end and cannot write its result. How long that takes
// depends on the build (a sanitizer build runs many times slower), so the test waits for
// the suspension itself before it mends the directory.
TEST(JobFaults, ADirectoryThatBreaksWhileTheJobRunsSuspendsItAndItContinuesLater) {
  ServiceOnDisk on_disk([](ServiceOptions& o) {
    o.infra_retries = 1000;
    o.retry_backoff_s = 0.2;
    o.retry_backoff_max_s = 0.2;
  });
  auto& dir = on_disk.dir;
  auto& store = on_disk.store;
  auto& svc = on_disk.svc;
  chute::Spec spec = tiny(6, 6000);
  spec.checkpoint.every_t = 0.3;
  const std::string id = svc.submit(spec, 0).job.job.id;
  const fs::path jd = dir.path() / "jobs" / id;
  ASSERT_TRUE(wait_for([&] { return svc.get(id)->job.checkpoints.size() >= 2; }));
  testing::internal::CaptureStderr();
  BrokenDirectory broken(jd, dir.path() / "away");
  ASSERT_TRUE(wait_for([&] { return svc.health().degraded; }));
  if (!wait_for([&] { return count(store, id, ev::kSuspended) >= 1; }, 120)) {
    const std::string log = testing::internal::GetCapturedStderr();
    broken.mend();
    FAIL() << "no suspended event while the directory was broken; job " << to_string(status_of(svc, id)) << "\n"
           << log;
  }
  // retried with the directory still broken (a retry every 0.2 s): never failed for it
  const std::int64_t events = store.stream_version(id);
  ASSERT_TRUE(wait_for([&] { return svc.get(id)->job.status == JobStatus::queued; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_NE(status_of(svc, id), JobStatus::failed);
  EXPECT_EQ(store.stream_version(id), events) << "a retry that cannot open the directory stores nothing";
  broken.mend();
  const bool ended = wait_for([&] { return is_final(status_of(svc, id)); }, 120);
  const std::string log = testing::internal::GetCapturedStderr();
  ASSERT_TRUE(ended) << log;
  EXPECT_EQ(status_of(svc, id), JobStatus::not_steady) << svc.get(id)->job.error << "\n" << log;  // as uninterrupted
  EXPECT_GE(count(store, id, ev::kSuspended), 1u);
  EXPECT_EQ(count(store, id, ev::kResumed), 1u);
  EXPECT_EQ(count(store, id, ev::kFailed), 0u);
  EXPECT_NE(log.find("job " + id + ": retry 1 of"), std::string::npos) << log;
  EXPECT_FALSE(svc.health().degraded) << svc.health().cause;
}

// Item: cancelling while the job's directory cannot be written ends cancelled, not failed.
TEST(JobFaults, CancellingWhileTheDirectoryIsUnwritableEndsCancelled) {
  ServiceOnDisk on_disk;
  auto& dir = on_disk.dir;
  auto& svc = on_disk.svc;
  chute::Spec spec = endless(7);
  spec.checkpoint.every_t = 0.3;
  const std::string id = svc.submit(spec, 0).job.job.id;
  const fs::path jd = dir.path() / "jobs" / id;
  ASSERT_TRUE(wait_for([&] { return !svc.get(id)->job.checkpoints.empty(); }));
  testing::internal::CaptureStderr();
  BrokenDirectory broken(jd, dir.path() / "away");
  svc.cancel(id);
  ASSERT_TRUE(wait_for([&] { return is_final(status_of(svc, id)); }));
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(status_of(svc, id), JobStatus::cancelled) << svc.get(id)->job.error;
  broken.mend();
  svc.resume(id);
  ASSERT_TRUE(wait_for([&] {
    const Job j = svc.get(id)->job;
    return j.status == JobStatus::running && j.resumes == 1;
  }));
  svc.cancel(id);
  EXPECT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::cancelled; }));
}

// Item: after a rejected checkpoint the job's list names exactly the files in its
// directory, once each, and every set-aside file keeps its own name.
TEST(JobFaults, AfterRejectedCheckpointsTheListMatchesTheDirectoryAndSetAsideFilesAreKept) {
  ServiceOnDisk on_disk;
  auto& dir = on_disk.dir;
  auto& svc = on_disk.svc;
  chute::Spec spec = endless(8);
  spec.checkpoint.every_t = 0.5;  // about 600 steps between checkpoints
  spec.checkpoint.keep = 3;
  const std::string id = svc.submit(spec, 0).job.job.id;
  const fs::path jd = dir.path() / "jobs" / id;
  const auto run_and_cancel = [&](std::size_t checkpoints) {
    ASSERT_TRUE(wait_for([&] {
      const Job j = svc.get(id)->job;
      return j.status == JobStatus::running && j.checkpoints.size() >= checkpoints;
    }));
    svc.cancel(id);
    ASSERT_TRUE(wait_for([&] { return status_of(svc, id) == JobStatus::cancelled; }));
  };
  const auto list_matches_directory = [&] {
    const Job j = svc.get(id)->job;
    std::set<std::string> listed;
    for (const CheckpointRef& c : j.checkpoints) listed.insert(c.file);
    EXPECT_EQ(listed.size(), j.checkpoints.size()) << "a file is listed twice";
    EXPECT_EQ(listed, checkpoints_on_disk(jd));
    EXPECT_LE(j.checkpoints.size(), 3u);
  };
  const auto corrupt = [&](std::size_t how_many) {
    const std::set<std::string> held = checkpoints_on_disk(jd);
    std::vector<std::string> files(held.begin(), held.end());
    std::sort(files.rbegin(), files.rend());  // newest first
    for (std::size_t k = 0; k < std::min(how_many, files.size()); ++k) {
      fs::resize_file(jd / files[k], fs::file_size(jd / files[k]) / 2);
    }
  };

  run_and_cancel(3);
  corrupt(1);
  svc.resume(id);
  run_and_cancel(3);
  list_matches_directory();
  for (int round = 0; round < 3; ++round) {  // every file refused: the run starts again from step 0
    corrupt(100);
    svc.resume(id);
    run_and_cancel(2);
    list_matches_directory();
  }
  const std::vector<std::string> aside = set_aside_files(jd);
  EXPECT_EQ(aside.size(), svc.get(id)->job.rejected_checkpoints.size());
  EXPECT_EQ(std::set<std::string>(aside.begin(), aside.end()).size(), aside.size());
  // a file of the same name refused in two rounds keeps both copies, under distinct names
  bool kept_twice = false;
  const std::string again = ".rejected.1";
  for (const std::string& n : aside) {
    if (n.size() > again.size() && n.compare(n.size() - again.size(), again.size(), again) == 0) {
      kept_twice = kept_twice || fs::exists(jd / n.substr(0, n.size() - 2));
    }
  }
  EXPECT_TRUE(kept_twice) << "no checkpoint name was set aside twice with both copies kept";
}
