#pragma once
// SHA-256 (FIPS 180-4), for content keys (duplicate submissions) and result checksums.
#include <string>
#include <string_view>

namespace chute::server {

/// The digest as 64 lowercase hex digits.
std::string sha256_hex(std::string_view data);

}  // namespace chute::server
