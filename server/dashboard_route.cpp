#include "server/dashboard_route.hpp"

#include <httplib.h>

#include <string>

#include "server/job_json.hpp"

namespace chute::server {

bool is_dashboard_path(std::string_view path) { return path == "/" || path.starts_with("/dashboard/"); }

void install_dashboard_route(httplib::Server& svr) {
  const auto serve = [](const httplib::Request& req, httplib::Response& res) {
    if (kDashboardFileCount == 0) {
      res.status = 503;
      res.set_content(wire(error_json("dashboard_not_built",
                                      "this chuted was built without its dashboard: uPlot was not installed in "
                                      "server/dashboard/node_modules at configure time (run scripts/setup.sh, or "
                                      "'npm ci --prefix server/dashboard' and cmake again); the /v1 API works")),
                      "application/json");
      return;
    }
    for (std::size_t i = 0; i < kDashboardFileCount; ++i) {
      const DashboardFile& f = kDashboardFiles[i];
      if (f.path != req.path) continue;
      res.set_header("Cache-Control", "no-cache");
      res.set_content(std::string(f.body), std::string(f.type) + "; charset=utf-8");
      return;
    }
    res.status = 404;
    res.set_content(wire(error_json("not_found", "the dashboard has no file " + req.path.substr(0, 80))),
                    "application/json");
  };
  svr.Get("/", serve);
  svr.Get("/dashboard/.*", serve);
}

}  // namespace chute::server
