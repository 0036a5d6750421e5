// Building sweep requests from flags and files.
#include "sweep_request.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "api_client.hpp"

namespace jamflow::client {
namespace {

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::string current;
  for (const char c : text) {
    if (c == separator) {
      parts.push_back(current);
      current.clear();
    } else if (c != ' ') {
      current += c;
    }
  }
  parts.push_back(current);
  return parts;
}

double parse_number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
    throw CliError(k_exit_usage, what + ": '" + text + "' is not a number");
  }
  return value;
}

struct Range {
  double min = 0.0;
  double max = 0.0;
  int count = 0;
  bool log = true;
};

std::optional<Range> parse_range_item(const std::string& item, const std::string& what) {
  const auto parts = split(item, ':');
  if (parts.size() == 1) return std::nullopt;
  const std::string form = what + ": range '" + item + "' must look like MIN:MAX:COUNTlog or MIN:MAX:COUNTlin";
  if (parts.size() != 3) throw CliError(k_exit_usage, form);
  Range range;
  range.min = parse_number(parts[0], what);
  range.max = parse_number(parts[1], what);
  std::string count = parts[2];
  if (count.size() > 3 && count.substr(count.size() - 3) == "log") {
    count.resize(count.size() - 3);
  } else if (count.size() > 3 && count.substr(count.size() - 3) == "lin") {
    range.log = false;
    count.resize(count.size() - 3);
  } else {
    throw CliError(k_exit_usage, form);
  }
  char* end = nullptr;
  const long n = std::strtol(count.c_str(), &end, 10);
  if (count.empty() || end != count.c_str() + count.size() || n < 1 || n > 10000) {
    throw CliError(k_exit_usage, what + ": range count in '" + item + "' must be an integer in [1, 10000]");
  }
  range.count = static_cast<int>(n);
  if (!(range.min <= range.max)) throw CliError(k_exit_usage, what + ": range '" + item + "' needs MIN <= MAX");
  if (range.log && !(range.min > 0.0)) {
    throw CliError(k_exit_usage, what + ": log range '" + item + "' needs MIN > 0 (use lin, or list 0 separately)");
  }
  return range;
}

nlohmann::json range_json(const Range& range) {
  return nlohmann::json{
      {"min", range.min}, {"max", range.max}, {"count", range.count}, {"spacing", range.log ? "log" : "lin"}};
}

}  // namespace

nlohmann::json parse_value_list(const std::string& text, const std::string& what) {
  nlohmann::json items = nlohmann::json::array();
  for (const auto& item : split(text, ',')) {
    if (item.empty()) throw CliError(k_exit_usage, what + ": empty item in '" + text + "'");
    if (const auto range = parse_range_item(item, what)) {
      items.push_back(range_json(*range));
    } else {
      items.push_back(parse_number(item, what));
    }
  }
  return items;
}

std::vector<std::int64_t> parse_integer_list(const std::string& text, const std::string& what) {
  std::vector<std::int64_t> values;
  for (const auto& item : split(text, ',')) {
    if (item.empty()) throw CliError(k_exit_usage, what + ": empty item in '" + text + "'");
    const auto range = parse_range_item(item, what);
    if (range && range->log) throw CliError(k_exit_usage, what + ": '" + item + "': integers take only lin ranges");
    const double first = range ? range->min : parse_number(item, what);
    const double last = range ? range->max : first;
    const int count = range ? range->count : 1;
    const double step = count > 1 ? (last - first) / (count - 1) : 0.0;
    for (int i = 0; i < count; ++i) {
      const double value = first + step * i;
      if (!(value >= 0.0) || value != std::floor(value) || value > 9007199254740992.0) {
        throw CliError(k_exit_usage, what + ": '" + item + "' must give non-negative integers");
      }
      values.push_back(static_cast<std::int64_t>(value));
    }
  }
  return values;
}

std::optional<nlohmann::json> parse_range(const std::string& text, const std::string& what) {
  if (text.find(',') != std::string::npos) return std::nullopt;
  const auto range = parse_range_item(text, what);
  if (!range) return std::nullopt;
  return range_json(*range);
}

nlohmann::json sweep_request_from_flags(const SweepFlags& flags) {
  nlohmann::json request = nlohmann::json::object();
  if (flags.name) request["name"] = *flags.name;
  if (flags.phi0.empty()) throw CliError(k_exit_usage, "--phi0 is required (e.g. --phi0 0.85,0.86)");
  if (flags.H.empty()) throw CliError(k_exit_usage, "--H is required (e.g. --H 20,40)");
  request["phi0"] = parse_value_list(flags.phi0, "--phi0");
  request["H"] = parse_value_list(flags.H, "--H");
  if (flags.fc_search) {
    nlohmann::json search = nlohmann::json::object();
    if (flags.ci) search["ci"] = *flags.ci;
    request["fc_search"] = search;
    if (flags.f) throw CliError(k_exit_usage, "--f and --fc-search exclude each other");
  } else if (flags.ci) {
    throw CliError(k_exit_usage, "--ci needs --fc-search (the f_c search stops when its interval is that narrow)");
  } else if (flags.f) {
    if (const auto range = parse_range(*flags.f, "--f")) {
      request["f_range"] = *range;
    } else {
      request["f"] = parse_value_list(*flags.f, "--f");
    }
  } else {
    throw CliError(k_exit_usage, "give the forces with --f (e.g. --f 0,1e-5:1e-3:12log) or use --fc-search");
  }
  if (!flags.settings.empty()) {
    nlohmann::json defaults = nlohmann::json::object();
    for (const auto& setting : flags.settings) {
      const auto eq = setting.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw CliError(k_exit_usage, "--set: '" + setting + "' must look like FIELD=VALUE (e.g. L=20)");
      }
      const std::string key = setting.substr(0, eq);
      const std::string value = setting.substr(eq + 1);
      auto parsed = nlohmann::json::parse(value, nullptr, false);
      defaults[key] = parsed.is_discarded() ? nlohmann::json(value) : parsed;
    }
    request["defaults"] = defaults;
  }
  if (flags.seeds) {
    request["seeds"] = parse_integer_list(*flags.seeds, "--seeds");
  }
  if (flags.priority) request["priority"] = *flags.priority;
  return request;
}

nlohmann::json sweep_request_from_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CliError(k_exit_usage, "cannot read the sweep file '" + path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  auto doc = nlohmann::json::parse(buffer.str(), nullptr, false);
  if (doc.is_discarded()) throw CliError(k_exit_usage, "the sweep file '" + path + "' is not valid JSON");
  if (!doc.is_object()) throw CliError(k_exit_usage, "the sweep file '" + path + "' must hold a JSON object");
  return doc;
}

}  // namespace jamflow::client
