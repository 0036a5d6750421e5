// Rendering of CLI tables (aligned text and CSV).
#include "table.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace jamflow::client {
namespace {

bool looks_numeric(const std::string& cell) {
  if (cell.empty()) return false;
  char* end = nullptr;
  std::strtod(cell.c_str(), &end);
  return end == cell.c_str() + cell.size();
}

std::vector<std::string> padded_row(const std::vector<std::string>& row, std::size_t width) {
  std::vector<std::string> cells(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(std::min(row.size(), width)));
  cells.resize(width);
  return cells;
}

// Display width in code points, so that "φ₀" counts as two columns, not five bytes.
std::size_t display_width(const std::string& text) {
  std::size_t width = 0;
  for (const unsigned char c : text) {
    if ((c & 0xC0U) != 0x80U) ++width;
  }
  return width;
}

std::string csv_cell(const std::string& cell) {
  if (cell.find_first_of(",\"\r\n") == std::string::npos) return cell;
  std::string quoted = "\"";
  for (const char c : cell) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

}  // namespace

std::string render_aligned(const Table& table) {
  const std::size_t n = table.columns.size();
  std::vector<std::vector<std::string>> rows;
  rows.reserve(table.rows.size());
  for (const auto& row : table.rows) {
    auto cells = padded_row(row, n);
    for (auto& cell : cells) {
      if (cell.empty()) cell.assign(1, '-');
    }
    rows.push_back(std::move(cells));
  }
  std::vector<std::size_t> widths(n, 0);
  std::vector<bool> numeric(n, true);
  for (std::size_t c = 0; c < n; ++c) {
    widths[c] = display_width(table.columns[c]);
    bool any_value = false;
    for (const auto& row : rows) {
      widths[c] = std::max(widths[c], display_width(row[c]));
      if (row[c] == "-") continue;
      any_value = true;
      if (!looks_numeric(row[c]) && row[c] != "nan" && row[c] != "inf" && row[c] != "-inf") numeric[c] = false;
    }
    if (!any_value) numeric[c] = false;
  }
  auto emit = [&](std::string& out, const std::vector<std::string>& cells) {
    std::string line;
    for (std::size_t c = 0; c < n; ++c) {
      const std::string padding(widths[c] - display_width(cells[c]), ' ');
      if (c > 0) line += "  ";
      line += numeric[c] ? padding + cells[c] : cells[c] + padding;
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  };
  std::string out;
  if (!table.title.empty()) out += table.title + "\n";
  emit(out, table.columns);
  std::vector<std::string> rule(n);
  for (std::size_t c = 0; c < n; ++c) rule[c] = std::string(widths[c], '-');
  emit(out, rule);
  for (const auto& row : rows) emit(out, row);
  return out;
}

std::string render_csv(const Table& table) {
  const std::size_t n = table.columns.size();
  std::string out;
  auto emit = [&](const std::vector<std::string>& cells) {
    for (std::size_t c = 0; c < n; ++c) {
      if (c > 0) out += ',';
      out += csv_cell(cells[c]);
    }
    out += '\n';
  };
  emit(table.columns);
  for (const auto& row : table.rows) emit(padded_row(row, n));
  return out;
}

std::string format_number(double value, int digits) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

std::string format_optional(const std::optional<double>& value, int digits) {
  return value ? format_number(*value, digits) : std::string();
}

}  // namespace jamflow::client
