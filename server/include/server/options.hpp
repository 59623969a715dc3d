#pragma once
// chuted's command line.
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "server/http_front.hpp"
#include "server/job_service.hpp"
#include "server/sqlite_store.hpp"

namespace chute::server {

struct DaemonOptions {
  ServiceOptions service;             ///< data_dir, workers, limits
  std::string host = "127.0.0.1";
  int port = 8080;                    ///< 0: any free port (printed at start)
  std::filesystem::path token_file;   ///< empty: no token
  FrontLimits front;                  ///< the HTTP front: request threads, connections, timeouts, body limit
  Durability durability = Durability::full;
};

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

extern const char* const kDaemonUsage;

DaemonOptions parse_daemon_options(const std::vector<std::string>& args);

/// 127.0.0.0/8, ::1 and "localhost".
bool is_loopback(const std::string& host);

/// The token in a token file: its first line, without surrounding white space; throws
/// UsageError for an unreadable or empty file.
std::string read_token(const std::filesystem::path& file);

/// $CHUTE_DATA, else $XDG_DATA_HOME/chute, else ~/.local/share/chute, else ./chute-data.
std::filesystem::path default_data_dir();

}  // namespace chute::server
