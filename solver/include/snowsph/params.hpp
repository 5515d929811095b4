// The scene parameters, each declared once: JSON pointer, type, unit, default, range, description. The same
// table drives validation (scene_json.cpp), the documentation (`snowsph params --markdown`, which makes
// docs/scene-format.md) and the service's process description.
#pragma once
#include <span>
#include <string>

namespace snowsph {

enum class ParamType { Number, Integer, Bool, String, Vector, BoolVector, Array, Object };

struct ParamSpec {
  const char* pointer;     // JSON pointer; "*" stands for any array index, e.g. "/walls/*/min"
  ParamType type;
  const char* unit;        // SI unit, "-" for dimensionless, "" for none
  const char* default_json;  // JSON text of the default; nullptr: required
  double min, max;         // inclusive range for numbers (and vector components)
  bool min_exclusive;      // range is (min, max] instead of [min, max]
  const char* choices;     // String: comma-separated allowed values; Rectangle-only etc.: see applies_to
  const char* applies_to;  // for wall items: comma-separated wall types the field belongs to; nullptr: all
  const char* description;
};

std::span<const ParamSpec> scene_params();
const ParamSpec* find_param(const std::string& pattern);  // by pattern, e.g. "/walls/*/min"
const char* to_string(ParamType t);
std::string range_text(const ParamSpec& p);  // "[0.0001, 10]", "(0, 1]", "one of: a, b", ...

// Markdown table of every parameter (docs/scene-format.md is generated from it).
std::string params_markdown();

}  // namespace snowsph
