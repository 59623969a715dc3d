// The real daemon under hostile connections, over real sockets: idle and byte-trickling
// clients, idle keep-alive connections and too many connections must not keep a fresh client
// waiting; incomplete headers are dropped at their deadline; bodies past --max-body get 413
// however they are framed; the bearer scheme is case-insensitive.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "e2e/daemon.hpp"
#include "server/test_util.hpp"

using namespace chute::e2e;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

int connect_to(int port) {
  const int fd = chute::e2e::connect_loopback(port);
  if (fd < 0) throw std::runtime_error("connect failed");
  return fd;
}

bool send_all(int fd, const std::string& s) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = send(fd, s.data() + done, s.size() - done, MSG_NOSIGNAL);
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

// Reads what the peer sends until it closes or `timeout_s` passes (`closed` says which), or
// until what it read ends with `enough` when that is given.
std::string read_until_close(int fd, double timeout_s, bool& closed, const std::string& enough = "") {
  std::string out;
  closed = false;
  const auto start = Clock::now();
  char buf[16 * 1024];
  while (seconds_since(start) < timeout_s) {
    if (!enough.empty() && out.size() >= enough.size() && out.compare(out.size() - enough.size(), enough.size(), enough) == 0) break;
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      closed = true;
      break;
    }
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

// Opens `n` connections that never send a byte.
std::vector<int> idle_connections(int port, int n) {
  std::vector<int> fds;
  for (int i = 0; i < n; ++i) fds.push_back(connect_to(port));
  return fds;
}

void close_all(std::vector<int>& fds) {
  for (int fd : fds) close(fd);
  fds.clear();
}

// `n` clients that each send one byte of a request every 2 to 4 s, and connect again when the
// server drops them, until destroyed.
class Tricklers {
 public:
  Tricklers(int port, int n) : port_(port) {
    for (int i = 0; i < n; ++i) threads_.emplace_back([this, i] { run(i); });
  }
  ~Tricklers() {
    stop_ = true;
    for (auto& t : threads_) t.join();
  }

 private:
  void run(int i) {
    std::mt19937 rng(static_cast<unsigned>(i));
    std::uniform_real_distribution<double> gap(2.0, 4.0);
    const std::string request = "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + std::string(200, 'x');
    int fd = chute::e2e::connect_loopback(port_);
    std::size_t at = 0;
    while (!stop_) {
      if (fd < 0 || send(fd, &request[at % request.size()], 1, MSG_NOSIGNAL) != 1) {
        if (fd >= 0) close(fd);
        fd = chute::e2e::connect_loopback(port_);  // -1 once the daemon is gone
      }
      ++at;
      const auto until = Clock::now() + std::chrono::duration<double>(gap(rng));
      while (!stop_ && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (fd >= 0) close(fd);
  }

  int port_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

struct Latencies {
  std::vector<double> ms;
  int failures = 0;
  double quantile(double q) const {
    if (ms.empty()) return 1e9;
    std::vector<double> s = ms;
    std::sort(s.begin(), s.end());
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(s.size()))) - 1;
    return s[std::min(i, s.size() - 1)];
  }
};

// `rounds` fresh clients, each on a new connection: GET /v1/health, then GET /v1/jobs.
// A request that fails or takes longer than 2 s counts as a failure; 3 failures end it.
void measure_fresh_clients(int port, int rounds, Latencies& health, Latencies& jobs) {
  for (int i = 0; i < rounds && health.failures + jobs.failures < 3; ++i) {
    httplib::Client c("127.0.0.1", port);
    c.set_connection_timeout(2, 0);
    c.set_read_timeout(2, 0);
    c.set_keep_alive(true);
    c.set_tcp_nodelay(true);
    for (auto [path, lat] : {std::pair{"/v1/health", &health}, std::pair{"/v1/jobs", &jobs}}) {
      const auto t0 = Clock::now();
      auto r = c.Get(path);
      const double ms = seconds_since(t0) * 1e3;
      if (!r || r->status != 200) {
        ++lat->failures;
      } else {
        lat->ms.push_back(ms);
      }
    }
  }
}

void expect_prompt(const char* what, const Latencies& lat, int rounds, double p99_ms) {
  std::printf("%s: %zu answered, %d failed, p50 %.1f ms, p99 %.1f ms\n", what, lat.ms.size(), lat.failures,
              lat.quantile(0.5), lat.quantile(0.99));
  EXPECT_EQ(lat.failures, 0) << what;
  EXPECT_EQ(static_cast<int>(lat.ms.size()), rounds) << what;
  EXPECT_LT(lat.quantile(0.99), p99_ms) << what;
}

std::string chunk(const std::string& data) {
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", data.size());
  return size + data + "\r\n";
}

// POSTs `body` to /v1/jobs as a chunked upload in 64 KiB chunks from a second thread, and
// returns the response: whatever the server sent until it closed or 20 s passed.
std::string chunked_upload(int port, const std::string& body, std::size_t repeat_to = 0) {
  const int fd = connect_to(port);
  std::atomic<bool> done{false};
  std::thread sender([&] {
    if (!send_all(fd, "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      "Transfer-Encoding: chunked\r\n\r\n")) {
      return;
    }
    std::size_t sent = 0;
    const std::size_t total = std::max(repeat_to, body.size());
    for (std::size_t at = 0; !done && sent < total; at += 64 * 1024) {
      // past the body, repeat white space: the document stays valid JSON however long it is
      const std::string piece = at < body.size() ? body.substr(at, 64 * 1024) : std::string(64 * 1024, ' ');
      if (!send_all(fd, chunk(piece))) return;
      sent += piece.size();
    }
    send_all(fd, "0\r\n\r\n");
  });
  bool closed = false;
  std::string out;
  const auto start = Clock::now();
  while (seconds_since(start) < 20) {
    out += read_until_close(fd, 0.2, closed);
    if (closed || out.find("\r\n\r\n") != std::string::npos) break;
  }
  done = true;
  shutdown(fd, SHUT_RDWR);
  sender.join();
  close(fd);
  return out;
}

// The same spec padded with white space to `size` bytes.
std::string padded(const std::string& doc, std::size_t size) { return doc + std::string(size - doc.size(), ' '); }

}  // namespace

TEST(HttpLimits, AFreshClientIsAnsweredPromptlyWhileIdleAndTricklingConnectionsAreOpen) {
  TempDaemon d({"--workers", "0"});
  std::vector<int> idle = idle_connections(d.port(), 200);
  Tricklers slow(d.port(), 10);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Latencies health, jobs;
  measure_fresh_clients(d.port(), 50, health, jobs);
  expect_prompt("GET /v1/health", health, 50, 100);
  expect_prompt("GET /v1/jobs", jobs, 50, 100);
  close_all(idle);
}

TEST(HttpLimits, ARequestWhoseHeadersAreNotCompleteInTimeIsDropped) {
  TempDaemon d({"--workers", "0", "--header-timeout", "1"});
  const int fd = connect_to(d.port());
  const std::string request = "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + std::string(100, 'x');
  const auto start = Clock::now();
  bool dropped = false;
  std::string reply;
  for (std::size_t i = 0; i < request.size() && seconds_since(start) < 6; ++i) {
    if (send(fd, &request[i], 1, MSG_NOSIGNAL) != 1) {
      dropped = true;
      break;
    }
    bool closed = false;
    reply += read_until_close(fd, 0.2, closed);
    if (closed) {
      dropped = true;
      break;
    }
  }
  const double after = seconds_since(start);
  close(fd);
  EXPECT_TRUE(dropped) << "still open after " << after << " s";
  EXPECT_GE(after, 0.9);
  EXPECT_LT(after, 3.0);
  EXPECT_NE(reply.find("408"), std::string::npos) << reply;
}

TEST(HttpLimits, IdleKeepAliveConnectionsHoldNoRequestThreadAndAreClosedWhenIdle) {
  TempDaemon d({"--workers", "0", "--http-threads", "2", "--keep-alive-idle", "2"});
  // 100 keep-alive connections that each get one answer and then stay silent
  std::vector<int> kept;
  int answered = 0;
  for (int i = 0; i < 100; ++i) {
    kept.push_back(connect_to(d.port()));
    ASSERT_TRUE(send_all(kept.back(), "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  }
  for (int fd : kept) {
    bool closed = false;
    answered += read_until_close(fd, 5, closed, "}").rfind("HTTP/1.1 200", 0) == 0;
  }
  EXPECT_EQ(answered, 100);
  Latencies health, jobs;
  measure_fresh_clients(d.port(), 20, health, jobs);
  expect_prompt("GET /v1/health", health, 20, 100);
  expect_prompt("GET /v1/jobs", jobs, 20, 100);
  // and the server closes each after its idle time
  const auto start = Clock::now();
  int closed_count = 0;
  for (int fd : kept) {
    bool closed = false;
    read_until_close(fd, std::max(0.1, 6.0 - seconds_since(start)), closed);
    closed_count += closed;
  }
  EXPECT_EQ(closed_count, 100);
  close_all(kept);
}

TEST(HttpLimits, PastMaxConnectionsTheOldestIdleConnectionMakesRoom) {
  TempDaemon d({"--workers", "0", "--max-connections", "20"});
  std::vector<int> idle = idle_connections(d.port(), 40);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  Latencies health, jobs;
  measure_fresh_clients(d.port(), 10, health, jobs);
  expect_prompt("GET /v1/health", health, 10, 100);
  expect_prompt("GET /v1/jobs", jobs, 10, 100);
  int closed_count = 0;
  for (int fd : idle) {
    bool closed = false;
    read_until_close(fd, 0.01, closed);
    closed_count += closed;
  }
  EXPECT_GE(closed_count, 20);  // at most 20 open at once, the fresh clients included
  close_all(idle);
}

TEST(HttpLimits, AChunkedBodyPastMaxBodyGets413) {
  TempDaemon d({"--workers", "0"});
  for (std::size_t size : {std::size_t{2} << 20, std::size_t{8} << 20}) {
    const std::string reply = chunked_upload(d.port(), padded(tiny_spec(1), size));
    EXPECT_EQ(reply.rfind("HTTP/1.1 413", 0), 0u) << size << " bytes: " << reply.substr(0, 300);
    EXPECT_NE(reply.find("payload_too_large"), std::string::npos) << reply.substr(0, 300);
  }
  // a chunked body one byte past the limit (262144) is refused, one at the limit is taken
  EXPECT_EQ(chunked_upload(d.port(), padded(tiny_spec(2), 262145)).rfind("HTTP/1.1 413", 0), 0u);
  EXPECT_EQ(chunked_upload(d.port(), padded(tiny_spec(2), 262144)).rfind("HTTP/1.1 201", 0), 0u);
  auto c = d.client();
  EXPECT_EQ(get_json(c, "/v1/jobs")["jobs"].size(), 1u);
}

TEST(HttpLimits, AnEndlessChunkedBodyIsRefusedWithoutReadingItAll) {
  TempDaemon d({"--workers", "0"});
  const auto start = Clock::now();
  const std::string reply = chunked_upload(d.port(), tiny_spec(1), std::size_t{4} << 30);
  EXPECT_EQ(reply.rfind("HTTP/1.1 413", 0), 0u) << reply.substr(0, 300);
  EXPECT_LT(seconds_since(start), 10.0);
  auto c = d.client();
  EXPECT_EQ(get_json(c, "/v1/health")["status"], "ok");
}

TEST(HttpLimits, CompressedOrUnframedBodiesCannotPassTheLimit) {
  TempDaemon d({"--workers", "0"});
  const std::string spec = tiny_spec(1);
  // a compressed body could inflate past any limit once decoded
  std::string reply = chute::e2e::raw_http(
      d.port(), "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Encoding: gzip\r\n"
                "Content-Length: 4\r\nConnection: close\r\n\r\nabcd");
  EXPECT_EQ(reply.rfind("HTTP/1.1 415", 0), 0u) << reply;
  // a transfer coding other than chunked
  reply = chute::e2e::raw_http(d.port(),
                               "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                               "Transfer-Encoding: gzip, chunked\r\nConnection: close\r\n\r\n0\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 501", 0), 0u) << reply;
  // neither length nor chunks: the body is empty, whatever follows is not read as one
  reply = chute::e2e::raw_http(d.port(), "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                         "Connection: close\r\n\r\n" + spec);
  EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  auto c = d.client();
  EXPECT_EQ(get_json(c, "/v1/jobs")["jobs"].size(), 0u);
  // a chunked body within the limit is taken
  EXPECT_EQ(chunked_upload(d.port(), spec).rfind("HTTP/1.1 201", 0), 0u);
}

TEST(HttpLimits, TheBearerSchemeIsCaseInsensitive) {
  chute::test::TempDir dir;
  const auto token_file = dir.path() / "token";
  std::ofstream(token_file) << "e2e-token-0123456789abcdef\n";
  Daemon d(dir.path() / "data", {"--workers", "0", "--token-file", token_file.string()});
  for (const char* scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    const std::string reply = chute::e2e::raw_http(
        d.port(), std::string("GET /v1/health HTTP/1.1\r\nHost: x\r\nAuthorization: ") + scheme +
                      "  e2e-token-0123456789abcdef\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(reply.rfind("HTTP/1.1 200", 0), 0u) << scheme << ": " << reply;
  }
  for (const char* wrong : {"Basic e2e-token-0123456789abcdef", "Bearer e2e-token-0123456789abcdeF",
                            "Bearere2e-token-0123456789abcdef", "e2e-token-0123456789abcdef"}) {
    const std::string reply = chute::e2e::raw_http(
        d.port(), std::string("GET /v1/health HTTP/1.1\r\nHost: x\r\nAuthorization: ") + wrong +
                      "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(reply.rfind("HTTP/1.1 401", 0), 0u) << wrong << ": " << reply;
  }
}

TEST(HttpLimits, AnEventsPageSaysTheStreamsLastVersion) {
  TempDaemon d({"--workers", "1"});
  auto c = d.client();
  const std::string id = post_json(c, "/v1/jobs", tiny_spec(3), 201)["id"];
  wait_final(c, id);
  const json all = get_json(c, "/v1/jobs/" + id + "/events");
  ASSERT_GE(all["events"].size(), 3u);
  const auto last = all["events"].back()["version"].get<std::int64_t>();
  EXPECT_EQ(all["last_version"], last);
  const json first = get_json(c, "/v1/jobs/" + id + "/events?limit=1");
  ASSERT_EQ(first["events"].size(), 1u);
  EXPECT_EQ(first["last_version"], last);
  const json none = get_json(c, "/v1/jobs/" + id + "/events?after=" + std::to_string(last));
  EXPECT_EQ(none["events"].size(), 0u);
  EXPECT_EQ(none["last_version"], last);
}

TEST(HttpLimits, ShutdownIsNotHeldByIdleTricklingOrKeptAliveConnections) {
  TempDaemon d({"--workers", "0"});
  std::vector<int> idle = idle_connections(d.port(), 50);
  const int kept = connect_to(d.port());
  ASSERT_TRUE(send_all(kept, "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  Tricklers slow(d.port(), 3);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto start = Clock::now();
  EXPECT_EQ(d.stop(SIGTERM, 20), 0);
  EXPECT_LT(seconds_since(start), 3.0);
  close(kept);
  close_all(idle);
}
