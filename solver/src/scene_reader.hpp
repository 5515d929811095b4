// Internal to the scene reader (scene_json.cpp, scene_json_flume.cpp): the JSON-pointer reader that checks
// every value against the parameter table (params.cpp) and collects violations, and the box helpers.
#pragma once
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "snowsph/params.hpp"
#include "snowsph/scene_json.hpp"

namespace snowsph::scene_detail {

using json = nlohmann::json;

// Pointer pattern of a concrete pointer: array indices become "*" ("/walls/3/min" -> "/walls/*/min").
inline std::string pattern_of(const std::string& ptr) {
  std::string out;
  std::size_t k = 0;
  while (k < ptr.size()) {
    const std::size_t next = ptr.find('/', k + 1);
    const std::string seg = ptr.substr(k + 1, next == std::string::npos ? std::string::npos : next - k - 1);
    const bool index = !seg.empty() && seg.find_first_not_of("0123456789") == std::string::npos;
    out += "/" + (index ? std::string("*") : seg);
    if (next == std::string::npos) break;
    k = next;
  }
  return out;
}

inline bool in_list(const char* list, const std::string& item) {
  if (!list) return true;
  std::stringstream s(list);
  for (std::string tok; std::getline(s, tok, ',');)
    if (tok == item) return true;
  return false;
}

class Reader {
 public:
  Reader(const json& doc, int dim) : doc_(doc), dim_(dim) {}
  std::vector<Violation> errors;
  json norm = json::object();

  void fail(const std::string& ptr, const json* v, const std::string& msg) {
    errors.push_back({ptr, v ? v->dump() : "", msg});
  }
  const json* at(const std::string& ptr) const {
    const json::json_pointer jp(ptr);
    return doc_.contains(jp) ? &doc_.at(jp) : nullptr;
  }
  bool present(const std::string& ptr) const { return at(ptr) != nullptr; }
  // Reports each of `keys` under `base` that the document sets: a key the chosen model, treatment or type
  // does not use is an error, not silently ignored.
  void unused(const std::string& base, std::initializer_list<const char*> keys, const std::string& why) {
    for (const char* k : keys)
      if (const json* v = at(base + "/" + k)) fail(base + "/" + k, v, why);
  }

  // The validated value at `ptr` (default filled in), or null on error / absent optional without default.
  json get(const std::string& ptr) {
    const ParamSpec* spec = find_param(pattern_of(ptr));
    if (!spec) throw std::logic_error("no parameter spec for " + ptr);
    const json* v = at(ptr);
    json val;
    if (!v || v->is_null()) {
      if (!spec->default_json) { fail(ptr, nullptr, "required " + std::string(to_string(spec->type)) + " is missing"); return {}; }
      val = json::parse(spec->default_json);
      if (!val.is_null()) norm[json::json_pointer(ptr)] = val;
      return val;
    }
    if (!check(ptr, *spec, *v)) return {};
    norm[json::json_pointer(ptr)] = *v;
    return *v;
  }
  double number(const std::string& ptr, double fallback = 0) {
    const json v = get(ptr);
    return v.is_number() ? v.get<double>() : fallback;
  }
  // (A value that failed its check reads as the fallback: the violation is already recorded.)
  bool flag(const std::string& ptr, bool fallback = false) {
    const json v = get(ptr);
    return v.is_boolean() ? v.get<bool>() : fallback;
  }
  std::string text(const std::string& ptr, const std::string& fallback = "") {
    const json v = get(ptr);
    return v.is_string() ? v.get<std::string>() : fallback;
  }
  Vec3 vec(const std::string& ptr, Vec3 fallback = {}) {
    const json v = get(ptr);
    if (!v.is_array()) return fallback;
    Vec3 out;
    for (int a = 0; a < dim_; ++a) out[a] = v[a].get<double>();
    return out;
  }

  // Reports keys that no parameter declares, walking objects and arrays of objects.
  void unknown_keys(const json& node, const std::string& ptr, const std::string& wall_type = "") {
    if (!node.is_object()) return;
    const std::string pat = pattern_of(ptr);
    for (const auto& [key, child] : node.items()) {
      const std::string cptr = ptr + "/" + key;
      const ParamSpec* spec = find_param(pat + "/" + key);
      if (!spec) { fail(cptr, &child, "unknown key"); continue; }
      if (!wall_type.empty() && !in_list(spec->applies_to, wall_type)) {
        fail(cptr, &child, "not used by walls of type '" + wall_type + "' (only: " + spec->applies_to + ")");
        continue;
      }
      if (spec->type == ParamType::Object) unknown_keys(child, cptr);
      if (spec->type == ParamType::Array && child.is_array())
        for (std::size_t i = 0; i < child.size(); ++i) {
          const json& item = child[i];
          const std::string iptr = cptr + "/" + std::to_string(i);
          if (!item.is_object()) { fail(iptr, &item, "must be an object"); continue; }
          std::string t;
          if (key == "walls" && item.contains("type") && item["type"].is_string()) t = item["type"];
          unknown_keys(item, iptr, t);
        }
    }
  }

 private:
  bool in_range(const ParamSpec& s, double x) const {
    if (!std::isfinite(x)) return false;
    return (s.min_exclusive ? x > s.min : x >= s.min) && x <= s.max;
  }
  bool check(const std::string& ptr, const ParamSpec& s, const json& v) {
    std::string range = range_text(s);
    if (s.unit[0] && std::string(s.unit) != "-") range.append(" ").append(s.unit);  // "[0, 10] Pa", not "[0, 10] -"
    switch (s.type) {
      case ParamType::Number:
        if (!v.is_number()) return fail(ptr, &v, "must be a number"), false;
        if (!in_range(s, v.get<double>())) return fail(ptr, &v, "out of range " + range), false;
        return true;
      case ParamType::Integer:
        if (!v.is_number_integer()) return fail(ptr, &v, "must be an integer"), false;
        if (!in_range(s, v.get<double>())) return fail(ptr, &v, "out of range " + range), false;
        return true;
      case ParamType::Bool:
        if (!v.is_boolean()) return fail(ptr, &v, "must be true or false"), false;
        return true;
      case ParamType::String:
        if (!v.is_string()) return fail(ptr, &v, "must be a string"), false;
        if (s.choices && !in_list(s.choices, v.get<std::string>())) return fail(ptr, &v, range), false;
        return true;
      case ParamType::Vector:
        if (!v.is_array() || static_cast<int>(v.size()) != dim_)
          return fail(ptr, &v, "must be an array of " + std::to_string(dim_) + " numbers (dimension " + std::to_string(dim_) + ")"), false;
        for (std::size_t a = 0; a < v.size(); ++a)
          if (!v[a].is_number() || !in_range(s, v[a].get<double>()))
            return fail(ptr + "/" + std::to_string(a), &v[a], "must be a number in " + range), false;
        return true;
      case ParamType::BoolVector:
        if (!v.is_array() || static_cast<int>(v.size()) != dim_)
          return fail(ptr, &v, "must be an array of " + std::to_string(dim_) + " booleans"), false;
        for (const auto& b : v)
          if (!b.is_boolean()) return fail(ptr, &v, "must hold only true/false"), false;
        return true;
      case ParamType::Array:
        if (!v.is_array()) return fail(ptr, &v, "must be an array"), false;
        return true;
      case ParamType::Object:
        if (!v.is_object()) return fail(ptr, &v, "must be an object"), false;
        return true;
    }
    return false;
  }
  const json& doc_;
  int dim_;
};

inline Box read_box(Reader& r, const std::string& base) {
  Box b{r.vec(base + "/min"), r.vec(base + "/max")};
  return b;
}

inline void check_box(Reader& r, const std::string& base, const Box& b, int dim) {
  if (!r.present(base + "/min") || !r.present(base + "/max")) return;  // already reported as missing
  // Nor when a corner was refused (not dim numbers, out of range): comparing what was read of it told a max of
  // 0.5 that it "must exceed min[0] = 0" (session 29).
  for (const Violation& v : r.errors)
    if (v.pointer.rfind(base + "/min", 0) == 0 || v.pointer.rfind(base + "/max", 0) == 0) return;
  for (int a = 0; a < dim; ++a)
    if (!(b.max[a] > b.min[a]))
      r.fail(base + "/max/" + std::to_string(a), r.at(base + "/max/" + std::to_string(a)),
             "must exceed min[" + std::to_string(a) + "] = " + std::to_string(b.min[a]));
}

// The /flume section (scene_json_flume.cpp): typed Flume, plus the snow block, the walls and the domain.
void read_flume(Reader& r, Scene& s, std::vector<std::string>& warnings);

}  // namespace snowsph::scene_detail
