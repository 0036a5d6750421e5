// The steady test's tolerances, which the steady and classify rules both read, and the parse
// function every stop_rule_<name>.cpp defines (parse_<name>: the table, stop_rule_table.cpp,
// declares and lists them from the file names). Internal to the kernel.
#pragma once

#include <memory>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "jamflow/stop_rule.hpp"

namespace jamflow::stop_rules {

// stop.rel_tol and stop.balance_tol, each in [1e-4, 0.5] (defaults WindowTolerances{}), after
// refusing keys outside "rule", those two and `more_keys`.
WindowTolerances read_window_tolerances(const nlohmann::json& doc, const std::set<std::string>& more_keys);
// Writes both into the canonical "stop" object.
void write_window_tolerances(const WindowTolerances& tolerances, nlohmann::json& stop);

}  // namespace jamflow::stop_rules
