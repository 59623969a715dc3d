// libFuzzer harness for chuted's HTTP request path. Each input is what one client sends on one
// connection: it goes over a real loopback connection through the front (head scan, deadlines,
// body framing and limits), the HTTP library's parser and the /v1 routes of a job service with
// an in-memory store and no workers. The head scanner and the chunked framing are also fed the
// input directly. Beyond the sanitizers it checks that every connection is answered or closed
// within 20 s, that an answer starts with an HTTP/1.1 status line, that the framing never counts
// more payload than its limit, and that the daemon still answers GET /v1/health afterwards.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>

#include "server/http_api.hpp"
#include "server/http_front.hpp"
#include "server/http_head.hpp"
#include "server/job_service.hpp"
#include "server/memory_store.hpp"

namespace {

using chute::server::FrontLimits;

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "http_request_fuzz: %s: %s\n", what, detail.c_str());
  std::abort();
}

constexpr std::size_t kMaxBody = 4096;

// short timeouts, so that a case the front holds on to ends quickly
constexpr FrontLimits kFuzzLimits{
    .threads = 4, .header_timeout_s = 2, .body_timeout_s = 2, .io_timeout_s = 2, .max_body = kMaxBody};

// The daemon's HTTP side on a free loopback port, for the whole run (never destroyed: libFuzzer
// ends the process).
struct Served {
  Served() : service(store, options()), server(kFuzzLimits) {
    chute::server::install_api(server, service, chute::server::HttpOptions{kMaxBody, "fuzz-token-0123456789"});
    port = server.bind("127.0.0.1", 0);
    if (port < 0) fail("bind", std::strerror(errno));
    thread = std::thread([this] { server.serve(); });
  }
  static chute::server::ServiceOptions options() {
    char tmpl[] = "/tmp/chute-http-fuzz-XXXXXX";
    if (!mkdtemp(tmpl)) fail("mkdtemp", std::strerror(errno));
    chute::server::ServiceOptions o;
    o.data_dir = tmpl;
    o.workers = 0;
    o.limits.max_queued = 100;
    return o;
  }
  chute::server::MemoryEventStore store;
  chute::server::JobService service;
  chute::server::HttpServer server;
  std::thread thread;
  int port = -1;
};

Served& served() {
  static Served* s = new Served();
  return *s;
}

// Sends `bytes`, closes the sending side, and returns all the daemon sends until it closes.
// libFuzzer's timer signal interrupts blocking calls here: EINTR means try again.
std::string exchange(int port, std::string_view bytes) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0) fail("socket", std::strerror(errno));
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    if (errno != EINTR) fail("connect", std::strerror(errno));
    // interrupted, the connection goes on: wait until it is writable and read its outcome
    pollfd p{fd, POLLOUT, 0};
    while (poll(&p, 1, 5000) < 0 && errno == EINTR) {
    }
    int err = 0;
    socklen_t len = sizeof err;
    getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) fail("connect", std::strerror(err));
  }
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the daemon refused and closed early: fine
    sent += static_cast<std::size_t>(n);
  }
  shutdown(fd, SHUT_WR);
  std::string reply;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  char buf[8192];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      close(fd);
      fail("no answer and no close within 20 s", std::to_string(reply.size()) + " bytes so far");
    }
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, static_cast<int>(left.count()));
    if (ready <= 0) continue;  // interrupted, or the time is up (checked above)
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  return reply;
}

bool status_line(const std::string& reply) {
  return reply.size() >= 12 && reply.compare(0, 9, "HTTP/1.1 ") == 0 && std::isdigit(static_cast<unsigned char>(reply[9])) &&
         std::isdigit(static_cast<unsigned char>(reply[10])) && std::isdigit(static_cast<unsigned char>(reply[11]));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);

  // the parts the front decides with, alone
  const chute::server::HeadScan scan = chute::server::scan_head(bytes, 2048, kMaxBody);
  if (scan.head) {
    if (scan.head->size > size || bytes.substr(scan.head->size - 3, 3) != "\n\r\n") fail("head end", std::string(bytes));
    if (scan.head->body == chute::server::BodyFraming::length && scan.head->length > kMaxBody) fail("length", "past max");
  }
  chute::server::ChunkedFraming framing(kMaxBody);
  framing.feed(bytes.data(), bytes.size());
  if (framing.payload() > kMaxBody) fail("chunked payload past the limit", std::to_string(framing.payload()));

  // the whole path
  Served& s = served();
  const std::string reply = exchange(s.port, bytes);
  if (!reply.empty() && !status_line(reply)) fail("not an HTTP/1.1 answer", reply.substr(0, 200));
  const std::string health = exchange(s.port, "GET /v1/health HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer fuzz-token-0123456789\r\nConnection: close\r\n\r\n");
  if (health.compare(0, 12, "HTTP/1.1 200") != 0) fail("health after the input", health.substr(0, 200));
  return 0;
}
