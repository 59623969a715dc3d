#pragma once
// nlohmann-json conversions of the spec (for the .cpp files at the JSON boundary).
#include <nlohmann/json.hpp>

#include "chute/spec/spec.hpp"

namespace chute {

nlohmann::json to_json_value(const Spec& spec);
/// Reads a JSON value into a validated spec; throws SpecError naming the field.
/// stored: the value is a canonical spec this program wrote, where an omitted
/// geometry.base means the lattice (see parse_stored_spec).
Spec from_json_value(const nlohmann::json& j, bool stored = false);
/// Parses a JSON document that is to hold a spec (or a request around one). Throws
/// nlohmann::json::parse_error when it is not JSON, and SpecError naming the field (its
/// dotted path, array elements as [i]) for a number beyond the range of a double.
nlohmann::json parse_spec_document(const std::string& text);

}  // namespace chute
