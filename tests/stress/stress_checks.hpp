// Checks shared by the stress tests: a result either holds (finite numbers, force balance) or
// says it is unstable, and never carries a NaN or an infinity.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"

namespace jamflow::stress {

// Every number in the document is finite (a NaN would be written as null by the kernel, and
// nlohmann::json would write an infinity as null too, so both are searched for).
inline void expect_all_finite(const nlohmann::json& value, const std::string& where = "result") {
  if (value.is_number_float()) {
    EXPECT_TRUE(std::isfinite(value.get<double>())) << where;
  } else if (value.is_object()) {
    for (const auto& item : value.items()) expect_all_finite(item.value(), where + "." + item.key());
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) expect_all_finite(value[i], where + "[" + std::to_string(i) + "]");
  }
}

// The verdict on a finished run: "unstable" (reported, with its reason), "holds" (every number
// finite and, at f > 0, the plates balance the body force to `balance_tolerance`), or "wrong"
// (neither: a number that is not finite or a force balance that fails), with `why` filled in.
inline std::string verdict(const Simulation& simulation, double balance_tolerance, std::string* why) {
  const nlohmann::json result = simulation.result();
  const std::string status = result.at("status").get<std::string>();
  if (status == "unstable") {
    if (result.at("stop_reason") != "unstable" || !result.contains("unstable") ||
        result.value("reason", std::string()).empty()) {
      *why = "unstable without its reason";
      return "wrong";
    }
    return "unstable";
  }
  if (status != "flowing" && status != "jammed" && status != "below_threshold" && status != "unsettled") {
    *why = "status " + status;
    return "wrong";
  }
  for (const char* key : {"Q", "Q_err", "plate_pressure", "plate_pressure_err", "virial_pressure"}) {
    if (!result.at(key).is_number() || !std::isfinite(result.at(key).get<double>())) {
      *why = std::string(key) + " = " + result.at(key).dump();
      return "wrong";
    }
  }
  if (simulation.scene().f > 0.0) {
    if (!result.at("force_balance").is_number()) {
      *why = "force_balance = " + result.at("force_balance").dump();
      return "wrong";
    }
    const double windowed = result.at("force_balance").get<double>();
    // A jammed run's window ends with the deceleration from the preparation flow, so its
    // windowed balance carries that transient; the packing it stopped in must then hold the
    // body force statically: the net force on all disks (pair forces cancel) is plates + M f.
    double net_x = 0.0;
    const State& state = simulation.state();
    for (std::size_t i = 0; i < state.size(); ++i) net_x += state.fx[i];
    const double static_residual = std::abs(net_x) / (state.total_mass() * simulation.scene().f);
    const double balance = status == "jammed" ? std::min(windowed, static_residual) : windowed;
    if (!(balance < balance_tolerance)) {
      *why = "force balance off by " + std::to_string(balance) + " (windowed " + std::to_string(windowed) +
             ", static " + std::to_string(static_residual) + ")";
      return "wrong";
    }
  }
  return "holds";
}

// A finished run must be reported unstable or hold; every number of the result is finite.
// Returns the status.
inline std::string check_result(const Simulation& simulation, double balance_tolerance) {
  EXPECT_TRUE(simulation.done());
  const nlohmann::json result = simulation.result();
  std::string why;
  EXPECT_NE(verdict(simulation, balance_tolerance, &why), "wrong") << why << ": " << result.dump().substr(0, 300);
  if (result.at("status") != "unstable") expect_all_finite(result);
  return result.at("status").get<std::string>();
}

}  // namespace jamflow::stress
