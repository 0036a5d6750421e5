// Server answers (flux, fc, pressure, collapse, sweeps, jobs) turned into tables for people
// and scripts, without hard-coding every field: arrays of objects become tables, scalars
// become "key: value" notes.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "table.hpp"

namespace jamflow::client {

// One flattened record: (dotted column name, scalar value) in column order.
using Record = std::vector<std::pair<std::string, nlohmann::json>>;

// Flattens an array of objects into records. Scalars and nested objects (dotted names:
// "bracket.below") become columns; an element holding arrays of objects is expanded into one
// record per inner element (the one named "points" or "rows" first, else the first such
// array), each carrying the outer element's columns. Arrays of numbers are left out.
std::vector<Record> flatten_records(const nlohmann::json& array);

// Columns ordered as `preferred` lists them (those present), then the others in order of
// first appearance. Numbers keep 6 significant digits, null and missing cells are empty.
Table records_table(const std::vector<Record>& records, const std::vector<std::string>& preferred);

struct Report {
  std::vector<std::pair<std::string, std::string>> notes;  // top-level scalars, dotted names
  std::vector<Table> tables;                               // one per array of objects
};

// Every array of objects reachable through objects from the root becomes a table titled by
// its dotted path ("fc_scaling.rows"), flattened as above; every scalar outside those arrays
// becomes a note. Tables come in the order of `table_order` (path names), then the others.
Report make_report(const nlohmann::json& answer, const std::vector<std::string>& preferred_columns,
                   const std::vector<std::string>& table_order = {});

// Human form: notes aligned as "key: value" lines, then each table with its title, a blank
// line between blocks. `include_notes` false prints the tables only.
std::string render_report(const Report& report, bool include_notes = true);
// CSV form: the tables only; several tables are separated by a blank line and each starts with
// a "# title" comment line (only when there is more than one).
std::string render_report_csv(const Report& report);

// The value of a cell as text (numbers to `digits` significant digits).
std::string cell_text(const nlohmann::json& value, int digits = 6);

// Columns shown first, per verb.
const std::vector<std::string>& preferred_columns();

}  // namespace jamflow::client
