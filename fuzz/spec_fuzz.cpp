// libFuzzer target: the spec parser, as `chute run` and the daemon's POST /v1/jobs use it.
// Any input must end in a spec or in a refusal (SpecError, or a JSON parse error on the
// daemon's path); nothing else may escape. A spec that is accepted must come back from its
// canonical JSON as the same spec. Build and run: scripts/fuzz-spec.sh.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "chute/spec/spec.hpp"
#include "chute/spec/spec_json.hpp"

namespace {

[[noreturn]] void broken(const char* what, const std::string& detail) {
  std::fprintf(stderr, "spec_fuzz: %s: %s\n", what, detail.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // the client's path
  std::string canonical;
  try {
    canonical = chute::spec_to_json(chute::parse_spec(text));
  } catch (const chute::SpecError& e) {
    if (e.field().empty() || e.reason().empty()) broken("a refusal without field or reason", e.what());
  }
  if (!canonical.empty()) {
    try {
      const std::string again = chute::spec_to_json(chute::parse_spec(canonical));
      if (again != canonical) broken("canonical JSON does not round-trip", canonical + " -> " + again);
    } catch (const chute::SpecError& e) {
      broken("the canonical JSON of an accepted spec is refused", canonical + ": " + e.what());
    }
  }
  // the daemon's path: the document first, then the spec
  try {
    const nlohmann::json doc = chute::parse_spec_document(text);
    const std::string mine = chute::spec_to_json(chute::from_json_value(doc));
    if (mine != canonical) broken("the daemon's path reads another spec", mine + " vs " + canonical);
  } catch (const nlohmann::json::parse_error&) {
  } catch (const chute::SpecError&) {
  }
  return 0;
}
