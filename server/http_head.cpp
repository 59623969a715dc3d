#include "server/http_head.hpp"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdlib>
#include <vector>

namespace chute::server {

namespace {

bool same_token(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

bool space_or_tab(char c) { return c == ' ' || c == '\t'; }

HeadScan refuse(int status, std::string code, std::string message) {
  return {std::nullopt, HeadRefusal{status, std::move(code), std::move(message)}};
}

}  // namespace

HeadScan scan_head(std::string_view bytes, std::size_t max_head, std::uint64_t max_body) {
  // The library ends a head at the first line that is exactly CRLF: after the first "\n\r\n".
  const std::size_t end = bytes.find("\n\r\n");
  if (end == std::string_view::npos || end + 3 > max_head) {
    if (bytes.size() > max_head) {
      return refuse(431, "header_too_large", "the request line and headers exceed " + std::to_string(max_head) + " bytes");
    }
    return {};
  }
  RequestHead head;
  head.size = end + 3;
  std::vector<std::string_view> lengths, transfer, encoding;
  std::size_t at = bytes.find('\n') + 1;  // past the request line
  while (at < end + 1) {
    const std::size_t eol = bytes.find('\n', at);
    std::string_view line = bytes.substr(at, eol - at);
    at = eol + 1;
    // the library skips lines that do not end in CRLF, takes the name up to ':' as it is and
    // the value without surrounding blanks; an empty value is no header
    if (line.empty() || line.back() != '\r') continue;
    line.remove_suffix(1);
    while (!line.empty() && space_or_tab(line.back())) line.remove_suffix(1);
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string_view name = line.substr(0, colon);
    std::string_view value = line.substr(colon + 1);
    while (!value.empty() && space_or_tab(value.front())) value.remove_prefix(1);
    if (value.empty()) continue;
    std::vector<std::string_view>* list = same_token(name, "Content-Length")      ? &lengths
                                          : same_token(name, "Transfer-Encoding") ? &transfer
                                          : same_token(name, "Content-Encoding")  ? &encoding
                                                                                  : nullptr;
    if (!list) continue;
    if (value.find('%') != std::string_view::npos) {
      return refuse(400, "bad_request", std::string(name) + " must not be percent-encoded");
    }
    list->push_back(value);
  }
  if (!encoding.empty() && !(encoding.size() == 1 && same_token(encoding[0], "identity"))) {
    return refuse(415, "unsupported_media_type", "compressed request bodies are not accepted (Content-Encoding)");
  }
  if (!transfer.empty()) {
    if (transfer.size() != 1 || !same_token(transfer[0], "chunked")) {
      return refuse(501, "not_implemented", "the only transfer coding accepted is 'chunked'");
    }
    if (!lengths.empty()) return refuse(400, "bad_request", "a request has Content-Length or Transfer-Encoding, not both");
    head.body = BodyFraming::chunked;
    return {head, std::nullopt};
  }
  if (lengths.size() > 1) return refuse(400, "bad_request", "Content-Length is given more than once");
  if (lengths.size() == 1) {
    const std::string_view v = lengths[0];
    if (v.size() > 19 || !std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      return refuse(400, "bad_request", "Content-Length must be a decimal byte count");
    }
    head.length = std::strtoull(std::string(v).c_str(), nullptr, 10);
    if (head.length > max_body) {
      return refuse(413, "payload_too_large",
                    "the request body exceeds this server's limit of " + std::to_string(max_body) + " bytes");
    }
    if (head.length > 0) head.body = BodyFraming::length;
  }
  return {head, std::nullopt};
}

void ChunkedFraming::feed(const char* p, std::size_t n) {
  for (std::size_t i = 0; i < n;) {
    switch (state_) {
      case State::data: {
        const std::uint64_t take = std::min<std::uint64_t>(remaining_, n - i);
        payload_ += take;
        remaining_ -= take;
        i += static_cast<std::size_t>(take);
        if (remaining_ == 0) state_ = State::data_end;
        break;
      }
      case State::size_line:
      case State::data_end:
      case State::last_line:
        line_ += p[i++];
        if (line_.size() > 4096) {
          state_ = State::bad;
        } else if (line_.back() == '\n') {
          end_of_line();
        }
        break;
      case State::done:
      case State::over:
      case State::bad:
        return;
    }
  }
}

void ChunkedFraming::end_of_line() {
  switch (state_) {
    case State::size_line: {
      // the same reading of the size as the library's (strtoul, base 16)
      char* end = nullptr;
      const unsigned long size = std::strtoul(line_.c_str(), &end, 16);
      if (end == line_.c_str() || size == ULONG_MAX) {
        state_ = State::bad;
      } else if (size == 0) {
        state_ = State::last_line;
      } else if (size > max_ || payload_ + size > max_) {
        state_ = State::over;
      } else {
        remaining_ = size;
        state_ = State::data;
      }
      break;
    }
    case State::data_end:
      // the library ends the body at a line other than CRLF after a chunk's data
      state_ = line_ == "\r\n" ? State::size_line : State::done;
      break;
    case State::last_line: state_ = State::done; break;
    default: break;
  }
  line_.clear();
}

}  // namespace chute::server
