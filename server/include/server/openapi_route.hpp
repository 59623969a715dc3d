#pragma once
// GET /v1/openapi.json: the API's OpenAPI 3 document (server/openapi.json, embedded at build time).
namespace httplib {
class Server;
}

namespace chute::server {

/// The document's text, as committed in server/openapi.json.
extern const char* const kOpenApiDocument;

void install_openapi_route(httplib::Server& svr);

}  // namespace chute::server
