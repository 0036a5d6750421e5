// Query-string numbers: decimal, once, in range (query_number.hpp).
#include "query_number.hpp"

#include <httplib.h>

#include <charconv>
#include <cmath>
#include <system_error>

#include "jamflow/http/request_error.hpp"

namespace jamflow::http {

namespace {

// The shortest decimal text that reads back as x.
std::string shortest(double x) {
  char text[32];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, x);
  return ec == std::errc() ? std::string(text, end) : std::to_string(x);
}

}  // namespace

std::optional<double> query_number(const httplib::Request& req, const std::string& key, double lo, double hi,
                                   LowerEnd lower) {
  if (!req.has_param(key)) return std::nullopt;
  const std::string range = std::string(lower == LowerEnd::open ? "(" : "[") + shortest(lo) + ", " + shortest(hi) + "]";
  if (req.get_param_value_count(key) > 1) {
    throw RequestError(400, key, key + " is given more than once; give one decimal number in " + range);
  }
  const std::string text = req.get_param_value(key);
  double x = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), x, std::chars_format::general);
  const bool above_lo = lower == LowerEnd::open ? x > lo : x >= lo;
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(x) || !above_lo ||
      !(x <= hi)) {
    throw RequestError(400, key, key + " must be a decimal number in " + range + ", got '" + text + "'");
  }
  return x;
}

}  // namespace jamflow::http
