#pragma once
// The dashboard: GET / and GET /dashboard/{file}, static files compiled into the daemon
// (server/dashboard/, with uPlot from server/dashboard/node_modules; see embed.cmake).
#include <cstddef>
#include <string_view>

namespace httplib {
class Server;
}

namespace chute::server {

struct DashboardFile {
  std::string_view path;  // as requested: "/" or "/dashboard/<name>"
  std::string_view type;  // media type (all are UTF-8 text)
  std::string_view body;
};

/// The embedded files; empty when uPlot was not installed at configure time.
extern const DashboardFile* const kDashboardFiles;
extern const std::size_t kDashboardFileCount;

/// True for the dashboard's paths: static files with no data, served without the token
/// (the page asks for it and sends it with its API requests).
bool is_dashboard_path(std::string_view path);

void install_dashboard_route(httplib::Server& svr);

}  // namespace chute::server
