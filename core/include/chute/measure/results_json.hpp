#pragma once
// profiles_json as an nlohmann::json value, for .cpp files that assemble a result
// document (Run::result). Kept apart from results.hpp so that the JSON
// header stays out of widely included headers.
#include <nlohmann/json.hpp>

#include "chute/measure/profiles.hpp"
#include "chute/spec/spec.hpp"

namespace chute::measure {

/// Same content as profiles_json (results.hpp): merge it into a result with j.update(...).
nlohmann::json profiles_json_value(const ProfileSampler& sampler, const Spec& spec, bool provisional);

}  // namespace chute::measure
