#pragma once
// A small HTTP client of chuted's /v1 API (cpp-httplib stays inside remote_client.cpp).
#include <functional>
#include <memory>
#include <string>

namespace chute::cli {

struct HttpReply {
  int status = 0;               ///< 0: no answer (see transport_error)
  std::string body;
  std::string transport_error;  ///< why there was no answer
  std::string header(const std::string& name) const;
  std::string headers_text;     ///< "Name: value\n" lines, for header()
};

/// The daemon to talk to unless --server says otherwise: $CHUTE_SERVER, or
/// http://127.0.0.1:8080 when it is unset or empty.
std::string default_server();
/// The bearer token unless --token-file says otherwise: $CHUTE_TOKEN, or none.
std::string default_token();

class ApiClient {
 public:
  /// base_url: "http://host:port"; token: sent as a bearer token when not empty.
  ApiClient(const std::string& base_url, const std::string& token);
  ~ApiClient();
  ApiClient(const ApiClient&) = delete;
  ApiClient& operator=(const ApiClient&) = delete;

  /// False for a URL cpp-httplib cannot use (a scheme other than http/https, no host).
  bool valid() const;
  HttpReply get(const std::string& path);
  HttpReply post(const std::string& path, const std::string& body, const std::string& content_type);
  /// GET whose 2xx body goes to on_data piece by piece as it arrives (on_data false: stop);
  /// another status's body is kept in the reply. `last_event_id`, when not empty, is sent
  /// as Last-Event-ID.
  HttpReply stream(const std::string& path, const std::string& last_event_id,
                   const std::function<bool(const char* data, std::size_t size)>& on_data);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chute::cli
