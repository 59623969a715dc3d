#include "server/http_front.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "server/http_head.hpp"
#include "server/job_json.hpp"

namespace chute::server {

namespace {

using Clock = std::chrono::steady_clock;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

int millis_until(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, INT_MAX));
}

// Waits until fd is readable (POLLIN) or writable (POLLOUT), at most until `until`.
bool wait_for(int fd, short what, Clock::time_point until) {
  for (;;) {
    pollfd p{fd, what, 0};
    const int r = ::poll(&p, 1, millis_until(until));
    if (r > 0) return true;
    if (r == 0 || errno != EINTR) return false;
  }
}

const char* reason_of(int status) {
  switch (status) {
    case 400: return "Bad Request";
    case 408: return "Request Timeout";
    case 413: return "Payload Too Large";
    case 415: return "Unsupported Media Type";
    case 431: return "Request Header Fields Too Large";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    default: return "Error";
  }
}

// A whole response that ends the connection, for the refusals the front makes itself.
std::string closing_response(const HeadRefusal& r) {
  const std::string body = wire(error_json(r.code, r.message));
  return "HTTP/1.1 " + std::to_string(r.status) + " " + reason_of(r.status) +
         "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\nConnection: close\r\n\r\n" + body;
}

// The bytes of one request as the library reads them: the head the front saw complete, then
// the body, counted and cut at max_body (413) or at its deadline (408).
class RequestStream final : public httplib::Stream {
 public:
  RequestStream(int fd, std::string head, const RequestHead& parsed, const FrontLimits& limits,
                const std::atomic<bool>& stopping)
      : fd_(fd),
        head_(std::move(head)),
        parsed_(parsed),
        limits_(limits),
        stopping_(stopping),
        body_deadline_(Clock::now() + seconds(limits.body_timeout_s)),
        framing_(limits.max_body) {}

  bool is_readable() const override {
    return at_ < head_.size() || wait_for(fd_, POLLIN, Clock::now() + seconds(limits_.io_timeout_s));
  }
  bool is_writable() const override {
    return !stopping_ && wait_for(fd_, POLLOUT, Clock::now() + seconds(limits_.io_timeout_s));
  }

  ssize_t read(char* ptr, size_t size) override {
    if (at_ < head_.size()) {
      const std::size_t n = std::min(size, head_.size() - at_);
      std::memcpy(ptr, head_.data() + at_, n);
      at_ += n;
      return static_cast<ssize_t>(n);
    }
    if (cut_ != 0) return -1;
    switch (parsed_.body) {
      case BodyFraming::none: return 0;
      case BodyFraming::length:
        if (consumed_ >= parsed_.length) return 0;
        size = static_cast<std::size_t>(std::min<std::uint64_t>(size, parsed_.length - consumed_));
        break;
      case BodyFraming::chunked:
        if (framing_.done()) return 0;
        break;
    }
    const ssize_t n = receive(ptr, size);
    if (n <= 0) return n;
    consumed_ += static_cast<std::uint64_t>(n);
    if (parsed_.body == BodyFraming::chunked) {
      framing_.feed(ptr, static_cast<std::size_t>(n));
      if (framing_.over_limit()) {
        cut_ = 413;
        return -1;
      }
      if (framing_.malformed()) return -1;
    }
    return n;
  }

  ssize_t write(const char* ptr, size_t size) override {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::send(fd_, ptr + done, size - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!wait_for(fd_, POLLOUT, Clock::now() + seconds(limits_.io_timeout_s))) return -1;
      } else {
        return -1;
      }
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(false, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(true, ip, port); }
  socket_t socket() const override { return fd_; }

  int cut_status() const { return cut_; }
  bool head_consumed() const { return at_ == head_.size(); }
  bool body_complete() const {
    switch (parsed_.body) {
      case BodyFraming::none: return true;
      case BodyFraming::length: return consumed_ >= parsed_.length;
      case BodyFraming::chunked: return framing_.done();
    }
    return false;
  }
  /// Reads and drops what is left of a body with a length, so that the connection can carry
  /// the next request; false when that failed.
  bool skip_rest() {
    char buf[16 * 1024];
    while (parsed_.body == BodyFraming::length && !body_complete()) {
      if (read(buf, sizeof buf) <= 0) return false;
    }
    return body_complete();
  }

 private:
  ssize_t receive(char* ptr, std::size_t size) {
    for (;;) {
      const ssize_t n = ::recv(fd_, ptr, size, MSG_DONTWAIT);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      const auto io_end = Clock::now() + seconds(limits_.io_timeout_s);
      if (Clock::now() >= body_deadline_ || !wait_for(fd_, POLLIN, std::min(io_end, body_deadline_))) {
        cut_ = 408;
        return -1;
      }
    }
  }

  void address(bool local, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    const int r = local ? ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len)
                        : ::getpeername(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    char text[INET6_ADDRSTRLEN] = "";
    port = 0;
    if (r == 0 && a.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
      ::inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text);
      port = ntohs(v4->sin_port);
    } else if (r == 0 && a.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
      ::inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text);
      port = ntohs(v6->sin6_port);
    }
    ip = text;
  }

  int fd_;
  std::string head_;
  std::size_t at_ = 0;
  RequestHead parsed_;
  const FrontLimits& limits_;
  const std::atomic<bool>& stopping_;
  Clock::time_point body_deadline_;
  std::uint64_t consumed_ = 0;
  ChunkedFraming framing_;
  int cut_ = 0;
};

thread_local const RequestStream* t_stream = nullptr;

}  // namespace

int cut_body_status() { return t_stream ? t_stream->cut_status() : 0; }

struct HttpServer::Impl {
  // A connection the front watches: for a request head, between requests, or while it drains
  // what a refused client still sends before it is closed.
  enum class Wait { head, idle, drain };
  struct Conn {
    int fd = -1;
    Wait wait = Wait::head;
    bool partial = false;                 // some of a head has arrived
    Clock::time_point since, deadline;
    std::size_t served = 0;               // requests answered on it
  };
  // A connection with a complete head, for a request thread.
  struct Ready {
    int fd;
    std::string head;
    RequestHead parsed;
    std::size_t served;
  };

  Impl(HttpServer& s, const FrontLimits& l)
      : server(s),
        limits(l),
        epoll_fd(::epoll_create1(EPOLL_CLOEXEC)),
        wake_fd(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
        spare_fd(::open("/dev/null", O_RDONLY | O_CLOEXEC)) {}

  HttpServer& server;
  FrontLimits limits;
  int listen_fd = -1;
  int epoll_fd = -1;
  int wake_fd = -1;
  int spare_fd = -1;  // closed to accept (and shed) one connection when out of descriptors
  std::atomic<bool> stopping{false};

  // the front thread's own
  std::unordered_map<int, Conn> waiting;

  std::mutex mu;
  std::condition_variable ready_cv;
  std::deque<Ready> ready;                   // under mu
  std::vector<Conn> returned;                // under mu: back from request threads
  bool front_done = false;                   // under mu
  std::atomic<int> answering{0};             // connections held by request threads

  void wake() {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd, &one, sizeof one);
  }

  std::size_t open_connections() {
    std::lock_guard lock(mu);
    return waiting.size() + ready.size() + returned.size() + static_cast<std::size_t>(answering.load());
  }

  // Watches `c` for new bytes; nullptr when it could not, and then it is closed.
  Conn* watch(Conn c) {
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
    ev.data.fd = c.fd;
    if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, c.fd, &ev) != 0) {
      ::close(c.fd);
      return nullptr;
    }
    return &(waiting[c.fd] = c);
  }

  void forget(int fd) {
    ::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, fd, nullptr);
    waiting.erase(fd);
  }

  void drop(int fd) {
    forget(fd);
    ::close(fd);
  }

  // Answers with `r` and drains what the client still sends for a while, so that it reads
  // the answer instead of a reset.
  void refuse(Conn& c, const HeadRefusal& r) {
    const std::string bytes = closing_response(r);
    [[maybe_unused]] const ssize_t n = ::send(c.fd, bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    ::shutdown(c.fd, SHUT_WR);
    c.wait = Wait::drain;
    c.deadline = Clock::now() + std::chrono::seconds(2);
    drain(c);
  }

  void drain(Conn& c) {
    char buf[16 * 1024];
    for (;;) {
      const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0) continue;
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
      drop(c.fd);  // the client closed, or the connection failed
      return;
    }
  }

  // New bytes on a waiting connection: is a whole head there? `hung_up`: the client has
  // closed its side, so a head that is not complete never will be.
  void readable(Conn& c, bool hung_up) {
    if (c.wait == Wait::drain) return drain(c);
    std::string peek(limits.max_head + 1, '\0');
    ssize_t n;
    do {
      n = ::recv(c.fd, peek.data(), peek.size(), MSG_PEEK | MSG_DONTWAIT);
    } while (n < 0 && errno == EINTR);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n <= 0) return drop(c.fd);
    peek.resize(static_cast<std::size_t>(n));
    const HeadScan scan = scan_head(peek, limits.max_head, limits.max_body);
    if (scan.refusal) return refuse(c, *scan.refusal);
    if (!scan.head) {
      if (hung_up) return drop(c.fd);
      if (!c.partial) {
        c.partial = true;
        c.wait = Wait::head;
        c.deadline = Clock::now() + seconds(limits.header_timeout_s);
      }
      return;
    }
    peek.resize(scan.head->size);
    Ready r{c.fd, std::move(peek), *scan.head, c.served};
    forget(c.fd);
    {
      std::lock_guard lock(mu);
      ready.push_back(std::move(r));
    }
    ready_cv.notify_one();
  }

  // Closes the connection that has waited longest, drains first; false when none waits.
  bool evict_one() {
    auto oldest = waiting.end();
    for (auto it = waiting.begin(); it != waiting.end(); ++it) {
      const bool better = oldest == waiting.end() || (it->second.wait == Wait::drain) > (oldest->second.wait == Wait::drain) ||
                          ((it->second.wait == Wait::drain) == (oldest->second.wait == Wait::drain) &&
                           it->second.since < oldest->second.since);
      if (better) oldest = it;
    }
    if (oldest == waiting.end()) return false;
    drop(oldest->first);
    return true;
  }

  void accept_all() {
    for (;;) {
      int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EINTR || errno == ECONNABORTED) continue;
        if ((errno == EMFILE || errno == ENFILE) && (evict_one() || spare_fd >= 0)) {
          if (!waiting.empty() || spare_fd < 0) continue;
          // nothing to evict: take the connection with the spare descriptor and close it
          ::close(spare_fd);
          fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
          if (fd >= 0) ::close(fd);
          spare_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
          continue;
        }
        return;  // EAGAIN: all taken
      }
      const int yes = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
      if (open_connections() >= static_cast<std::size_t>(limits.max_connections) && !evict_one()) {
        if (Conn* c = watch(Conn{fd, Wait::head, false, Clock::now(), Clock::now(), 0})) refuse(*c, {503, "unavailable", "too many connections: every one is being answered"});
        continue;
      }
      const auto now = Clock::now();
      watch(Conn{fd, Wait::head, false, now, now + seconds(limits.header_timeout_s), 0});
    }
  }

  void take_returned() {
    std::vector<Conn> back;
    {
      std::lock_guard lock(mu);
      back.swap(returned);
    }
    for (const Conn& c : back) {
      Conn* w = watch(c);
      if (w && w->wait == Wait::drain) drain(*w);
    }
  }

  void expire() {
    const auto now = Clock::now();
    std::vector<int> due;
    for (auto& [fd, c] : waiting) {
      if (c.deadline <= now) due.push_back(fd);
    }
    for (int fd : due) {
      Conn& c = waiting[fd];
      if (c.wait == Wait::head && c.partial) {
        refuse(c, {408, "request_timeout", "the request head was not complete in time"});
      } else {
        drop(fd);
      }
    }
  }

  void front_loop() {
    std::vector<epoll_event> events(256);
    auto last_expiry = Clock::now();
    while (!stopping) {
      const int n = ::epoll_wait(epoll_fd, events.data(), static_cast<int>(events.size()), 50);
      for (int i = 0; i < n; ++i) {
        const int fd = events[static_cast<std::size_t>(i)].data.fd;
        if (fd == listen_fd) {
          accept_all();
        } else if (fd == wake_fd) {
          std::uint64_t v;
          [[maybe_unused]] const ssize_t r = ::read(wake_fd, &v, sizeof v);
          take_returned();
        } else if (auto it = waiting.find(fd); it != waiting.end()) {
          readable(it->second, (events[static_cast<std::size_t>(i)].events & (EPOLLRDHUP | EPOLLHUP | EPOLLERR)) != 0);
        }
      }
      if (Clock::now() - last_expiry >= std::chrono::milliseconds(50)) {
        expire();
        last_expiry = Clock::now();
      }
    }
    std::lock_guard lock(mu);
    front_done = true;
    for (auto& [fd, c] : waiting) ::close(fd);
    waiting.clear();
    for (Ready& r : ready) ::close(r.fd);
    ready.clear();
    for (Conn& c : returned) ::close(c.fd);
    returned.clear();
    ready_cv.notify_all();
  }

  // Hands a connection back to the front, or closes it when the front is gone.
  void give_back(Conn c) {
    {
      std::lock_guard lock(mu);
      if (!front_done && !stopping) {
        returned.push_back(c);
        c.fd = -1;
      }
    }
    if (c.fd >= 0) {
      ::close(c.fd);
    } else {
      wake();
    }
  }

  // Takes the head off the socket: the front only peeked at it.
  static bool consume_head(int fd, std::string& head, const FrontLimits& limits) {
    std::size_t got = 0;
    while (got < head.size()) {
      const ssize_t n = ::recv(fd, head.data() + got, head.size() - got, MSG_DONTWAIT);
      if (n > 0) {
        got += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!wait_for(fd, POLLIN, Clock::now() + seconds(limits.io_timeout_s))) return false;
      } else {
        return false;
      }
    }
    return true;
  }

  void answer(Ready r) {
    if (!consume_head(r.fd, r.head, limits)) {
      ::close(r.fd);
      return;
    }
    RequestStream strm(r.fd, std::move(r.head), r.parsed, limits, stopping);
    const bool last = r.served + 1 >= limits.max_requests_per_connection || stopping;
    bool client_closes = false;
    t_stream = &strm;
    const bool ok = server.process_request(strm, last, client_closes, nullptr);
    t_stream = nullptr;
    const auto now = Clock::now();
    if (!ok || last || client_closes || stopping || !strm.head_consumed()) {
      ::close(r.fd);
      return;
    }
    if (strm.cut_status() != 0 || (!strm.body_complete() && !strm.skip_rest())) {
      // the rest of the body is not read: drain it for a while and close
      ::shutdown(r.fd, SHUT_WR);
      give_back(Conn{r.fd, Wait::drain, false, now, now + std::chrono::seconds(2), r.served + 1});
      return;
    }
    give_back(Conn{r.fd, Wait::idle, false, now, now + seconds(limits.keep_alive_idle_s), r.served + 1});
  }

  void request_thread() {
    for (;;) {
      std::unique_lock lock(mu);
      ready_cv.wait(lock, [&] { return !ready.empty() || front_done; });
      if (ready.empty()) return;
      Ready r = std::move(ready.front());
      ready.pop_front();
      ++answering;
      lock.unlock();
      answer(std::move(r));
      --answering;
    }
  }
};

HttpServer::HttpServer(const FrontLimits& limits) : impl_(std::make_unique<Impl>(*this, limits)) {
  // only the Keep-Alive header the library writes reads these two
  keep_alive_timeout_sec_ = static_cast<time_t>(std::ceil(limits.keep_alive_idle_s));
  keep_alive_max_count_ = limits.max_requests_per_connection;
  set_payload_max_length(limits.max_body);
}

HttpServer::~HttpServer() {
  for (int fd : {impl_->listen_fd, impl_->epoll_fd, impl_->wake_fd, impl_->spare_fd}) {
    if (fd >= 0) ::close(fd);
  }
}

const FrontLimits& HttpServer::limits() const { return impl_->limits; }

int HttpServer::bind(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  if (::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0) {
    errno = EADDRNOTAVAIL;
    return -1;
  }
  int fd = -1;
  for (addrinfo* a = found; a && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);  // not SO_REUSEPORT: one daemon per port
    if (::bind(fd, a->ai_addr, a->ai_addrlen) != 0 || ::listen(fd, 1024) != 0) {
      const int e = errno;
      ::close(fd);
      fd = -1;
      errno = e;
    }
  }
  ::freeaddrinfo(found);
  if (fd < 0) return -1;
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  impl_->listen_fd = fd;
  // the library stops writing content providers' output once this is invalid
  svr_sock_ = fd;
  return bound.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
                                     : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
}

bool HttpServer::serve() {
  Impl& m = *impl_;
  if (m.listen_fd < 0) return false;
  if (m.epoll_fd < 0 || m.wake_fd < 0) return false;
  for (int fd : {m.listen_fd, m.wake_fd}) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    ::epoll_ctl(m.epoll_fd, EPOLL_CTL_ADD, fd, &ev);
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < m.limits.threads; ++i) threads.emplace_back([&m] { m.request_thread(); });
  m.front_loop();
  for (auto& t : threads) t.join();
  return true;
}

void HttpServer::stop() {
  impl_->stopping = true;
  svr_sock_ = INVALID_SOCKET;  // streaming and provided answers end at their next piece
  impl_->wake();
}

}  // namespace chute::server
