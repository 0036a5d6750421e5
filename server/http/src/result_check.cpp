// The result schema's checks (see result_check.hpp).
#include "result_check.hpp"

#include <algorithm>

#include "result_schema.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;

bool has_type(const json& value, const std::string& type) {
  if (type == "null") return value.is_null();
  if (type == "boolean") return value.is_boolean();
  if (type == "string") return value.is_string();
  if (type == "object") return value.is_object();
  if (type == "array") return value.is_array();
  if (type == "number") return value.is_number();
  if (type == "integer") {
    if (value.is_number_integer()) return true;
    if (!value.is_number_float()) return false;
    const double x = value.get<double>();
    return x == static_cast<double>(static_cast<long long>(x));  // 10.0 is an integer (JSON Schema)
  }
  return false;
}

// A short rendering of a value for a message (markup and long strings are cut, not echoed whole).
std::string shown(const json& value) {
  std::string text = value.dump(-1, ' ', true, json::error_handler_t::replace);
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

class Checker {
 public:
  explicit Checker(const json& schema) : m_root(schema) {}

  std::optional<SchemaViolation> check(const json& value, const json& schema, const std::string& field) const {
    if (schema.contains("$ref")) {
      const std::string ref = schema["$ref"].get<std::string>();
      if (ref.rfind("#/$defs/", 0) == 0) {
        std::optional<SchemaViolation> inner = check(value, m_root.at("$defs").at(ref.substr(8)), field);
        if (inner) return inner;
      } else if (!value.is_object()) {
        return SchemaViolation{field, field + " must be an object (" + ref + "), got " + shown(value)};
      }
    }
    if (schema.contains("type")) {
      const json& type = schema["type"];
      const std::vector<std::string> types =
          type.is_array() ? type.get<std::vector<std::string>>() : std::vector<std::string>{type.get<std::string>()};
      if (std::none_of(types.begin(), types.end(), [&](const std::string& t) { return has_type(value, t); })) {
        std::string allowed;
        for (const auto& t : types) allowed += (allowed.empty() ? "" : " or ") + t;
        return SchemaViolation{field, field + " must be " + allowed + ", got " + shown(value)};
      }
    }
    if (schema.contains("enum")) {
      const json& options = schema["enum"];
      if (std::find(options.begin(), options.end(), value) == options.end()) {
        return SchemaViolation{field, field + " must be one of " + options.dump() + ", got " + shown(value)};
      }
    }
    if (schema.contains("const") && value != schema["const"]) {
      return SchemaViolation{field, field + " must be " + schema["const"].dump() + ", got " + shown(value)};
    }
    if (value.is_number()) {
      if (auto v = bound(value, schema, field)) return v;
    }
    if (value.is_object()) {
      if (schema.contains("required")) {
        for (const auto& key : schema["required"]) {
          if (!value.contains(key.get<std::string>())) {
            const std::string missing = field + "." + key.get<std::string>();
            return SchemaViolation{missing, missing + " is required"};
          }
        }
      }
      if (schema.contains("properties")) {
        for (const auto& [key, property] : schema["properties"].items()) {
          if (!value.contains(key)) continue;
          if (auto v = check(value[key], property, field + "." + key)) return v;
        }
      }
    }
    if (value.is_array() && schema.contains("items")) {
      for (std::size_t i = 0; i < value.size(); ++i) {
        if (auto v = check(value[i], schema["items"], field + "[" + std::to_string(i) + "]")) return v;
      }
    }
    return std::nullopt;
  }

 private:
  static std::optional<SchemaViolation> bound(const json& value, const json& schema, const std::string& field) {
    const double x = value.get<double>();
    const auto refuse = [&](const char* relation, const json& limit) {
      return SchemaViolation{field, field + " must be " + relation + " " + limit.dump() + ", got " + shown(value)};
    };
    if (schema.contains("minimum") && !(x >= schema["minimum"].get<double>())) return refuse(">=", schema["minimum"]);
    if (schema.contains("maximum") && !(x <= schema["maximum"].get<double>())) return refuse("<=", schema["maximum"]);
    if (schema.contains("exclusiveMinimum") && !(x > schema["exclusiveMinimum"].get<double>())) {
      return refuse(">", schema["exclusiveMinimum"]);
    }
    if (schema.contains("exclusiveMaximum") && !(x < schema["exclusiveMaximum"].get<double>())) {
      return refuse("<", schema["exclusiveMaximum"]);
    }
    return std::nullopt;
  }

  const json& m_root;
};

}  // namespace

std::optional<SchemaViolation> check_result(const json& result) {
  static const json schema = json::parse(detail::k_result_schema);
  return Checker(schema).check(result, schema, "result");
}

}  // namespace jamflow::http
