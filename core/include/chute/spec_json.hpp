#pragma once
// nlohmann-json conversions of the spec (for the .cpp files at the JSON boundary).
#include <nlohmann/json.hpp>

#include "chute/spec.hpp"

namespace chute {

nlohmann::json to_json_value(const Spec& spec);
/// Reads a JSON value into a validated spec; throws SpecError naming the field.
Spec from_json_value(const nlohmann::json& j);

}  // namespace chute
