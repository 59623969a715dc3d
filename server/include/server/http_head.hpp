#pragma once
// What chuted's HTTP front reads of a request before a request thread takes it: whether its
// head is complete, how its body is framed, and refusals that need no thread. The rules follow
// what the HTTP library will read, so that the front and the library agree on where a request
// ends; anything they could disagree on is refused.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace chute::server {

enum class BodyFraming { none, length, chunked };

struct RequestHead {
  std::size_t size = 0;  ///< bytes of the request line and headers, blank line included
  BodyFraming body = BodyFraming::none;
  std::uint64_t length = 0;  ///< Content-Length, for BodyFraming::length
};

struct HeadRefusal {
  int status = 400;
  std::string code;
  std::string message;
};

struct HeadScan {
  std::optional<RequestHead> head;       ///< complete and acceptable
  std::optional<HeadRefusal> refusal;    ///< answer this and close
  // neither: the head is not complete yet
};

/// Looks at the first bytes a client sent: a head longer than max_head gets 431, a
/// Content-Length past max_body 413, a compressed body 415, a transfer coding other than
/// chunked 501, ambiguous framing (both, or repeated, or percent-encoded) 400.
HeadScan scan_head(std::string_view bytes, std::size_t max_head, std::uint64_t max_body);

/// Follows chunked framing byte by byte as the library reads it, to count the payload, cut it
/// at the limit and know where the body ends.
class ChunkedFraming {
 public:
  explicit ChunkedFraming(std::uint64_t max_payload) : max_(max_payload) {}
  void feed(const char* p, std::size_t n);
  bool done() const { return state_ == State::done; }
  bool over_limit() const { return state_ == State::over; }
  bool malformed() const { return state_ == State::bad; }
  std::uint64_t payload() const { return payload_; }

 private:
  enum class State { size_line, data, data_end, last_line, done, over, bad };
  void end_of_line();

  std::uint64_t max_;
  std::uint64_t payload_ = 0;
  std::uint64_t remaining_ = 0;
  std::string line_;
  State state_ = State::size_line;
};

}  // namespace chute::server
