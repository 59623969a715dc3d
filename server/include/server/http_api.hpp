#pragma once
// The HTTP API under /v1 (docs/api.md): handlers parse the request, call the job service
// and answer JSON. They never simulate and never touch files other than through the service.
#include <cstddef>
#include <string>

namespace httplib {
class Server;
}

namespace chute::server {

class JobService;
class CampaignService;

struct HttpOptions {
  std::size_t max_body = 256 * 1024;  ///< larger request bodies get 413 [bytes]
  std::string token;                  ///< non-empty: every request needs "Authorization: Bearer <token>"
  int max_json_depth = 32;            ///< deeper request documents get 400
  CampaignService* campaigns = nullptr;  ///< non-null: the /v1/campaigns routes too (server/campaigns.hpp)
};

/// Registers every route, the error and exception handlers, and the limits on `svr`.
void install_api(httplib::Server& svr, JobService& service, const HttpOptions& options);

}  // namespace chute::server
