// Generic flattening of server answers into CLI tables.
#include "report.hpp"

#include <algorithm>
#include <set>

namespace jamflow::client {
namespace {

bool is_array_of_objects(const nlohmann::json& value) {
  return value.is_array() && !value.empty() &&
         std::all_of(value.begin(), value.end(), [](const nlohmann::json& v) { return v.is_object(); });
}

bool is_scalar(const nlohmann::json& value) { return value.is_primitive(); }

// Scalars of an object (recursing into nested objects) and the inner arrays of objects.
void collect(const nlohmann::json& object, const std::string& prefix, Record& scalars,
             std::vector<std::pair<std::string, const nlohmann::json*>>& arrays) {
  for (const auto& [key, value] : object.items()) {
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (is_scalar(value)) {
      scalars.emplace_back(name, value);
    } else if (value.is_object()) {
      collect(value, name, scalars, arrays);
    } else if (is_array_of_objects(value)) {
      arrays.emplace_back(name, &value);
    } else if (value.is_array() && value.empty()) {
      // An empty list of points: nothing to expand.
    }
  }
}

void flatten_into(const nlohmann::json& element, const Record& outer, std::vector<Record>& out) {
  Record scalars = outer;
  std::vector<std::pair<std::string, const nlohmann::json*>> arrays;
  collect(element, "", scalars, arrays);
  if (arrays.empty()) {
    out.push_back(std::move(scalars));
    return;
  }
  auto chosen = arrays.begin();
  for (auto it = arrays.begin(); it != arrays.end(); ++it) {
    if (it->first == "points" || it->first == "rows") {
      chosen = it;
      break;
    }
  }
  for (const auto& inner : *chosen->second) flatten_into(inner, scalars, out);
}

void find_tables(const nlohmann::json& object, const std::string& prefix, Report& report,
                 std::vector<std::pair<std::string, const nlohmann::json*>>& arrays) {
  for (const auto& [key, value] : object.items()) {
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (is_scalar(value)) {
      report.notes.emplace_back(name, cell_text(value));
    } else if (value.is_object()) {
      find_tables(value, name, report, arrays);
    } else if (is_array_of_objects(value)) {
      arrays.emplace_back(name, &value);
    } else if (value.is_array() &&
               std::all_of(value.begin(), value.end(), [](const auto& v) { return v.is_primitive(); })) {
      std::string joined;
      for (const auto& v : value) joined += (joined.empty() ? "" : ", ") + cell_text(v);
      report.notes.emplace_back(name, joined.empty() ? "(none)" : joined);
    }
  }
}

}  // namespace

std::string cell_text(const nlohmann::json& value, int digits) {
  if (value.is_null()) return "";
  if (value.is_string()) return value.get<std::string>();
  if (value.is_boolean()) return value.get<bool>() ? "true" : "false";
  if (value.is_number_integer()) return std::to_string(value.get<std::int64_t>());
  if (value.is_number_unsigned()) return std::to_string(value.get<std::uint64_t>());
  if (value.is_number_float()) return format_number(value.get<double>(), digits);
  return value.dump();
}

std::vector<Record> flatten_records(const nlohmann::json& array) {
  std::vector<Record> out;
  if (!array.is_array()) return out;
  for (const auto& element : array) {
    if (element.is_object()) flatten_into(element, {}, out);
  }
  return out;
}

Table records_table(const std::vector<Record>& records, const std::vector<std::string>& preferred) {
  std::vector<std::string> seen;
  std::set<std::string> known;
  for (const auto& record : records) {
    for (const auto& [name, value] : record) {
      if (known.insert(name).second) seen.push_back(name);
    }
  }
  Table table;
  for (const auto& name : preferred) {
    if (known.count(name)) table.columns.push_back(name);
  }
  for (const auto& name : seen) {
    if (std::find(table.columns.begin(), table.columns.end(), name) == table.columns.end()) {
      table.columns.push_back(name);
    }
  }
  for (const auto& record : records) {
    std::vector<std::string> row(table.columns.size());
    for (const auto& [name, value] : record) {
      const auto it = std::find(table.columns.begin(), table.columns.end(), name);
      row[static_cast<std::size_t>(it - table.columns.begin())] = cell_text(value);
    }
    table.rows.push_back(std::move(row));
  }
  return table;
}

Report make_report(const nlohmann::json& answer, const std::vector<std::string>& preferred_columns,
                   const std::vector<std::string>& table_order) {
  Report report;
  std::vector<std::pair<std::string, const nlohmann::json*>> arrays;
  if (answer.is_object()) {
    find_tables(answer, "", report, arrays);
  } else if (is_array_of_objects(answer)) {
    arrays.emplace_back("", &answer);
  }
  std::stable_sort(arrays.begin(), arrays.end(), [&](const auto& a, const auto& b) {
    const auto rank = [&](const std::string& path) {
      const auto it = std::find(table_order.begin(), table_order.end(), path);
      return static_cast<std::size_t>(it - table_order.begin());
    };
    return rank(a.first) < rank(b.first);
  });
  for (const auto& [path, array] : arrays) {
    Table table = records_table(flatten_records(*array), preferred_columns);
    table.title = path;
    report.tables.push_back(std::move(table));
  }
  return report;
}

std::string render_report(const Report& report, bool include_notes) {
  std::string out;
  if (include_notes && !report.notes.empty()) {
    std::size_t width = 0;
    for (const auto& [key, value] : report.notes) width = std::max(width, key.size());
    for (const auto& [key, value] : report.notes) {
      out += key + ":" + std::string(width - key.size() + 1, ' ') + (value.empty() ? "-" : value) + "\n";
    }
  }
  for (const auto& table : report.tables) {
    if (!out.empty()) out += "\n";
    Table titled = table;
    if (!titled.title.empty()) titled.title += ":";
    out += titled.rows.empty() ? titled.title + " (no rows)\n" : render_aligned(titled);
  }
  return out;
}

std::string render_report_csv(const Report& report) {
  std::string out;
  const bool several = report.tables.size() > 1;
  for (const auto& table : report.tables) {
    if (!out.empty()) out += "\n";
    if (several) out += "# " + table.title + "\n";
    out += render_csv(table);
  }
  return out;
}

const std::vector<std::string>& preferred_columns() {
  static const std::vector<std::string> columns = {"id",
                                                   "name",
                                                   "state",
                                                   "phi0",
                                                   "phi0_requested",
                                                   "H",
                                                   "f",
                                                   "Q",
                                                   "Q_err",
                                                   "status",
                                                   "f_c",
                                                   "f_low",
                                                   "f_high",
                                                   "below",
                                                   "above",
                                                   "bracket.below",
                                                   "bracket.above",
                                                   "P",
                                                   "P_err",
                                                   "dphi",
                                                   "phi0_minus_phi_c",
                                                   "fcH",
                                                   "fc_H",
                                                   "x",
                                                   "y",
                                                   "mu_s"};
  return columns;
}

}  // namespace jamflow::client
