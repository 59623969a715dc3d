#pragma once
// A small HTTP client of chuted's /v1 API (cpp-httplib stays inside remote_client.cpp).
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chute::cli
