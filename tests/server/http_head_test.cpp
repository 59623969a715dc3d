// The front's reading of request heads and chunked bodies: where a head ends, which framing
// it declares, which heads are refused before any thread reads them, and the chunked payload
// counted and cut at its limit exactly where the HTTP library would end the body.
#include <gtest/gtest.h>

#include <string>

#include "server/http_head.hpp"

using chute::server::BodyFraming;
using chute::server::ChunkedFraming;
using chute::server::scan_head;

namespace {

int refusal_status(const std::string& head, std::uint64_t max_body = 1000) {
  const auto scan = scan_head(head, 4096, max_body);
  return scan.refusal ? scan.refusal->status : 0;
}

std::uint64_t payload_of(const std::string& body, std::uint64_t max, bool* done = nullptr, bool* over = nullptr) {
  ChunkedFraming f(max);
  for (char c : body) f.feed(&c, 1);  // byte by byte, as the library reads framing lines
  ChunkedFraming whole(max);
  whole.feed(body.data(), body.size());
  EXPECT_EQ(whole.payload(), f.payload());
  EXPECT_EQ(whole.done(), f.done());
  if (done) *done = f.done();
  if (over) *over = f.over_limit();
  return f.payload();
}

}  // namespace

TEST(HttpHead, AHeadEndsAtTheFirstBlankLineAndIsIncompleteBefore) {
  const std::string head = "GET /v1/health HTTP/1.1\r\nHost: x\r\n\r\n";
  for (std::size_t n = 0; n < head.size(); ++n) {
    const auto scan = scan_head(head.substr(0, n), 4096, 1000);
    EXPECT_FALSE(scan.head || scan.refusal) << n;
  }
  const auto scan = scan_head(head + "GET /next", 4096, 1000);
  ASSERT_TRUE(scan.head);
  EXPECT_EQ(scan.head->size, head.size());
  EXPECT_EQ(scan.head->body, BodyFraming::none);
}

TEST(HttpHead, TheFramingIsReadFromTheHeadersInAnyCase) {
  auto scan = scan_head("POST /v1/jobs HTTP/1.1\r\ncontent-length:  12 \r\n\r\n", 4096, 1000);
  ASSERT_TRUE(scan.head);
  EXPECT_EQ(scan.head->body, BodyFraming::length);
  EXPECT_EQ(scan.head->length, 12u);
  scan = scan_head("POST /v1/jobs HTTP/1.1\r\nTRANSFER-ENCODING: Chunked\r\n\r\n", 4096, 1000);
  ASSERT_TRUE(scan.head);
  EXPECT_EQ(scan.head->body, BodyFraming::chunked);
  // a line without CR is skipped by the library, so it frames nothing here either
  scan = scan_head("POST /v1/jobs HTTP/1.1\r\nContent-Length: 5\n\r\n", 4096, 1000);
  ASSERT_TRUE(scan.head);
  EXPECT_EQ(scan.head->body, BodyFraming::none);
}

TEST(HttpHead, HeadsThatCouldPassTheLimitOrBeReadTwoWaysAreRefused) {
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: 1001\r\n\r\n"), 413);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: 1000\r\n\r\n"), 0);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: 99999999999999999999\r\n\r\n"), 400);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: +5\r\n\r\n"), 400);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: 5\r\nContent-Length: 5\r\n\r\n"), 400);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n"), 400);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nTransfer-Encoding: %63hunked\r\n\r\n"), 400);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nTransfer-Encoding: gzip, chunked\r\n\r\n"), 501);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Encoding: gzip\r\n\r\n"), 415);
  EXPECT_EQ(refusal_status("POST / HTTP/1.1\r\nContent-Encoding: identity\r\n\r\n"), 0);
  const auto scan = scan_head("GET /" + std::string(5000, 'a'), 4096, 1000);
  ASSERT_TRUE(scan.refusal);
  EXPECT_EQ(scan.refusal->status, 431);
}

TEST(HttpHead, ChunkedPayloadIsCountedAndTheBodyEndsWhereTheLibraryEndsIt) {
  bool done = false, over = false;
  EXPECT_EQ(payload_of("5\r\nhello\r\n6;ext=1\r\n world\r\n0\r\n\r\n", 1000, &done, &over), 11u);
  EXPECT_TRUE(done);
  EXPECT_FALSE(over);
  // a line other than CRLF after a chunk's data ends the body in the library: here too
  EXPECT_EQ(payload_of("3\r\nabcX\r\n", 1000, &done), 3u);
  EXPECT_TRUE(done);
  EXPECT_EQ(payload_of("a\r\n0123", 1000, &done), 4u);
  EXPECT_FALSE(done);
}

TEST(HttpHead, ChunkedPayloadPastTheLimitIsCutBeforeItIsRead) {
  bool over = false;
  EXPECT_EQ(payload_of("4\r\nabcd\r\n4\r\nefgh\r\n0\r\n\r\n", 8, nullptr, &over), 8u);
  EXPECT_FALSE(over);
  EXPECT_EQ(payload_of("4\r\nabcd\r\n5\r\nefghi\r\n", 8, nullptr, &over), 4u);
  EXPECT_TRUE(over);
  EXPECT_EQ(payload_of("fffffffffffffff\r\nxx", 8, nullptr, &over), 0u);
  EXPECT_TRUE(over);
  // sizes the library refuses (no digits, or ULONG_MAX) are malformed here
  for (const char* line : {"zz\r\n", "ffffffffffffffff\r\n", "-1\r\n"}) {
    ChunkedFraming bad(8);
    bad.feed(line, std::char_traits<char>::length(line));
    EXPECT_TRUE(bad.malformed()) << line;
  }
}
