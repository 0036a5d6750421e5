// Plain tables for the CLI: aligned columns for people, CSV for scripts.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace jamflow::client {

// A table of already-formatted cells. An empty cell means "no value" (shown as "-" in the
// aligned form, left empty in CSV). Every row has as many cells as there are columns;
// shorter rows are padded with empty cells, longer ones are a programming error (truncated).
struct Table {
  std::string title;  // printed above the aligned form; not part of the CSV
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};

// Columns separated by two spaces; numeric cells right-aligned, text left-aligned; a rule
// of dashes under the header. Ends with a newline.
std::string render_aligned(const Table& table);
// RFC 4180: a header line, then one line per row; cells holding a comma, a quote or a line
// break are quoted, quotes doubled. Lines end with "\n".
std::string render_csv(const Table& table);

// Numbers in the shortest form that keeps `digits` significant digits ("%.*g"); non-finite
// values as "nan"/"inf"/"-inf".
std::string format_number(double value, int digits = 6);
// "-" style empty cell for a missing value.
std::string format_optional(const std::optional<double>& value, int digits = 6);

}  // namespace jamflow::client
