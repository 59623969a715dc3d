#pragma once
// chuted's HTTP front. One thread accepts connections and watches them under epoll, without
// reading, until a complete request head has arrived (under a deadline); only then does a
// request thread read and answer the request, through the routes registered on the
// httplib::Server base. After each answer a keep-alive connection goes back to the front, so an
// idle, slow or silent client holds a file descriptor, never a request thread. Bodies are
// counted as they are read, however they are framed, and cut at the limit.
#include <httplib.h>

#include <cstddef>
#include <memory>
#include <string>

namespace chute::server {

struct FrontLimits {
  int max_connections = 512;        ///< open at once; past it the connection waiting longest is closed
  int threads = 16;                 ///< requests answered at once; an open streaming response holds one
  double header_timeout_s = 5;      ///< a request head must be complete this long after the connection or its first byte
  double keep_alive_idle_s = 5;     ///< a keep-alive connection without a new request for this long is closed
  double body_timeout_s = 30;       ///< a request body must be complete this long after its head
  double io_timeout_s = 5;          ///< the longest wait for one read or write while answering
  std::size_t max_body = 256 * 1024;  ///< larger request bodies get 413 [bytes]
  std::size_t max_head = 32 * 1024;   ///< request line and headers [bytes]; longer heads get 431
  std::size_t max_requests_per_connection = 1000;
};

/// The status to answer instead of the library's 400 when the request the calling thread reads
/// had its body cut: 413 (past max_body) or 408 (past body_timeout_s); 0 otherwise.
int cut_body_status();

class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(const FrontLimits& limits);
  ~HttpServer() override;
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Listens on host:port (0: any free port); returns the port, or -1 with errno set.
  int bind(const std::string& host, int port);
  /// Serves until stop(); returns false when not bound.
  bool serve();
  /// Ends serve(): no new requests are read, those being answered finish, streaming responses
  /// see their sink unwritable. Safe from any thread, before or during serve().
  void stop();

  const FrontLimits& limits() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chute::server
