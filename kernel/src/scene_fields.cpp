// Scene field readers and printers (scene_fields.hpp).
#include "scene_fields.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "jamflow/scene.hpp"

namespace jamflow::scene_fields {

using nlohmann::json;

std::string format_number(double value) {
  for (int precision = 1; precision < 17; ++precision) {
    std::ostringstream out;
    out.precision(precision);
    out << value;
    // strtod, not std::stod: stod throws on a subnormal such as 4.9e-324 (ERANGE).
    if (std::strtod(out.str().c_str(), nullptr) == value) return out.str();
  }
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

std::string ascii_only(const std::string& text) {
  static constexpr char k_hex[] = "0123456789abcdef";
  std::string out;
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      out += c;
    } else {
      out += "\\x";
      out += k_hex[byte >> 4];
      out += k_hex[byte & 0xf];
    }
  }
  return out;
}

[[noreturn]] void refuse(const std::string& field, const std::string& message) { throw SceneError(field, message); }

double read_number(const json& doc, const std::string& key, const std::string& field) {
  const json& value = doc.at(key);
  if (!value.is_number()) refuse(field, field + " must be a number, got " + std::string(value.type_name()));
  const double x = value.get<double>();
  if (!std::isfinite(x)) refuse(field, field + " must be finite");
  return canonical_number(x);
}

double read_in_range(const json& doc, const std::string& key, const std::string& field, double lo, double hi,
                     bool lo_open) {
  const double x = read_number(doc, key, field);
  const bool below = lo_open ? !(x > lo) : !(x >= lo);
  if (below || !(x <= hi)) {
    refuse(field, field + " must be in " + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
                      "], got " + format_number(x));
  }
  return x;
}

std::int64_t read_integer(const json& doc, const std::string& key, const std::string& field, std::int64_t lo,
                          std::int64_t hi) {
  const json& value = doc.at(key);
  if (!value.is_number()) refuse(field, field + " must be an integer, got " + std::string(value.type_name()));
  if (value.is_number_float()) {
    const double x = value.get<double>();
    if (!std::isfinite(x) || x != std::floor(x) || std::abs(x) > 9.0e15) {
      refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                        format_number(x));
    }
  }
  if (value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) {
    refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  const auto n = value.is_number_float() ? static_cast<std::int64_t>(value.get<double>()) : value.get<std::int64_t>();
  if (n < lo || n > hi) {
    refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                      std::to_string(n));
  }
  return n;
}

void refuse_unknown_keys(const json& doc, const std::set<std::string>& allowed, const std::string& prefix) {
  for (const auto& item : doc.items()) {
    if (!allowed.contains(item.key())) {
      std::string list;
      for (const auto& key : allowed) list += (list.empty() ? "" : ", ") + key;
      refuse(prefix + item.key(), "unknown field '" + prefix + item.key() + "' (allowed: " + list + ")");
    }
  }
}

}  // namespace jamflow::scene_fields
