#include "server/openapi_route.hpp"

#include <httplib.h>

namespace chute::server {

void install_openapi_route(httplib::Server& svr) {
  svr.Get("/v1/openapi.json", [](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    res.set_content(kOpenApiDocument, "application/json");
  });
}

}  // namespace chute::server
