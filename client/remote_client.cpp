#include "remote_client.hpp"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace chute::cli {

namespace {

HttpReply reply_of(const httplib::Result& r) {
  HttpReply out;
  if (!r) {
    out.transport_error = httplib::to_string(r.error());
    return out;
  }
  out.status = r->status;
  out.body = r->body;
  for (const auto& [k, v] : r->headers) out.headers_text += k + ": " + v + "\n";
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::string default_server() {
  const char* env = std::getenv("CHUTE_SERVER");
  return env && *env ? env : "http://127.0.0.1:8080";
}

std::string default_token() {
  const char* env = std::getenv("CHUTE_TOKEN");
  return env ? env : "";
}

std::string HttpReply::header(const std::string& name) const {
  const std::string want = lower(name) + ": ";
  std::size_t pos = 0;
  while (pos < headers_text.size()) {
    const std::size_t end = headers_text.find('\n', pos);
    const std::string line = headers_text.substr(pos, end - pos);
    if (lower(line.substr(0, want.size())) == want) return line.substr(want.size());
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return "";
}

struct ApiClient::Impl {
  explicit Impl(const std::string& url) : client(url) {}
  httplib::Client client;
};

ApiClient::ApiClient(const std::string& base_url, const std::string& token) : impl_(std::make_unique<Impl>(base_url)) {
  impl_->client.set_connection_timeout(5, 0);
  impl_->client.set_read_timeout(30, 0);
  impl_->client.set_write_timeout(30, 0);
  impl_->client.set_keep_alive(true);
  impl_->client.set_tcp_nodelay(true);
  if (!token.empty()) impl_->client.set_bearer_token_auth(token);
}

ApiClient::~ApiClient() = default;

bool ApiClient::valid() const { return impl_->client.is_valid(); }

HttpReply ApiClient::get(const std::string& path) { return reply_of(impl_->client.Get(path)); }

HttpReply ApiClient::stream(const std::string& path, const std::string& last_event_id,
                            const std::function<bool(const char*, std::size_t)>& on_data) {
  httplib::Headers headers{{"Accept", "text/event-stream"}};
  if (!last_event_id.empty()) headers.emplace("Last-Event-ID", last_event_id);
  int status = 0;
  std::string error_body;
  auto r = impl_->client.Get(
      path, headers,
      [&](const httplib::Response& res) {
        status = res.status;
        return true;
      },
      [&](const char* data, std::size_t size) {
        if (status >= 200 && status < 300) return on_data(data, size);
        error_body.append(data, size);
        return true;
      });
  HttpReply out = reply_of(r);
  if (r) out.body = error_body;
  return out;
}

HttpReply ApiClient::post(const std::string& path, const std::string& body, const std::string& content_type) {
  return reply_of(impl_->client.Post(path, body, content_type));
}

}  // namespace chute::cli
