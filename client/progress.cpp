// Parsing and formatting of sweep progress.
#include "progress.hpp"

#include <cmath>
#include <cstdio>

#include "api_client.hpp"

namespace jamflow::client {
namespace {

std::optional<double> number_at(const nlohmann::json& doc, std::initializer_list<const char*> keys) {
  for (const char* key : keys) {
    if (doc.is_object() && doc.contains(key) && doc[key].is_number()) return doc[key].get<double>();
  }
  return std::nullopt;
}

std::string string_at(const nlohmann::json& doc, const char* key) {
  if (!doc.is_object() || !doc.contains(key)) return "";
  if (doc[key].is_string()) return doc[key].get<std::string>();
  if (doc[key].is_number_integer()) return std::to_string(doc[key].get<std::int64_t>());
  return "";
}

}  // namespace

SweepProgress parse_sweep_progress(const nlohmann::json& sweep) {
  if (!sweep.is_object() || !sweep.contains("counts") || !sweep["counts"].is_object()) {
    throw CliError(k_exit_server, "the server's sweep answer has no job counts");
  }
  SweepProgress p;
  p.id = string_at(sweep, "id");
  p.name = string_at(sweep, "name");
  p.kind = string_at(sweep, "kind");
  const auto& counts = sweep["counts"];
  for (const auto& [state, n] : counts.items()) {
    if (state != "total" && n.is_number_integer()) p.counts[state] = n.get<std::int64_t>();
  }
  auto count = [&](const char* state) {
    const auto it = p.counts.find(state);
    return it == p.counts.end() ? std::int64_t{0} : it->second;
  };
  std::int64_t sum = 0;
  for (const auto& [state, n] : p.counts) sum += n;
  p.total = counts.contains("total") && counts["total"].is_number_integer() ? counts["total"].get<std::int64_t>() : sum;
  p.finished = count("done") + count("failed") + count("cancelled");
  p.particle_steps_done = number_at(sweep, {"particle_steps_done"});
  p.particle_steps_per_s = number_at(sweep, {"particle_steps_per_s"});
  p.particle_steps_remaining = number_at(sweep, {"particle_steps_remaining_estimate"});
  p.eta_s = number_at(sweep, {"eta_s"});
  p.ended = count("queued") + count("running") == 0;
  return p;
}

std::string format_duration(std::optional<double> seconds) {
  if (!seconds || !std::isfinite(*seconds) || *seconds < 0) return "-";
  const auto s = static_cast<std::int64_t>(std::llround(*seconds));
  char buffer[32];
  if (s < 60) {
    std::snprintf(buffer, sizeof buffer, "%llds", static_cast<long long>(s));
  } else if (s < 3600) {
    std::snprintf(buffer, sizeof buffer, "%lldm%02llds", static_cast<long long>(s / 60),
                  static_cast<long long>(s % 60));
  } else {
    std::snprintf(buffer, sizeof buffer, "%lldh%02lldm", static_cast<long long>(s / 3600),
                  static_cast<long long>((s % 3600) / 60));
  }
  return buffer;
}

std::string format_rate(std::optional<double> per_second) {
  if (!per_second || !std::isfinite(*per_second) || *per_second < 0) return "- particle-steps/s";
  char buffer[48];
  const double r = *per_second;
  if (r >= 1e9) {
    std::snprintf(buffer, sizeof buffer, "%.1f G ", r / 1e9);
  } else if (r >= 1e6) {
    std::snprintf(buffer, sizeof buffer, "%.1f M ", r / 1e6);
  } else if (r >= 1e3) {
    std::snprintf(buffer, sizeof buffer, "%.1f k ", r / 1e3);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.0f ", r);
  }
  return std::string(buffer) + "particle-steps/s";
}

namespace {

std::optional<double> eta_of(const SweepProgress& p, std::optional<double> rate) {
  if (p.eta_s) return p.eta_s;
  if (p.ended) return 0.0;
  if (rate && *rate > 0 && p.particle_steps_remaining) return *p.particle_steps_remaining / *rate;
  return std::nullopt;
}

}  // namespace

std::string format_progress_bar(const SweepProgress& p, std::optional<double> rate, int bar_width) {
  const double fraction = p.total > 0 ? static_cast<double>(p.finished) / static_cast<double>(p.total) : 0.0;
  const int filled = static_cast<int>(std::floor(fraction * bar_width + 1e-9));
  std::string bar(1, '[');
  bar.append(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(bar_width - filled), '.');
  bar += ']';
  std::string line = bar + " " + std::to_string(p.finished) + "/" + std::to_string(p.total) + " jobs";
  const auto failed = p.counts.count("failed") ? p.counts.at("failed") : 0;
  if (failed > 0) line += " (" + std::to_string(failed) + " failed)";
  line += "  " + format_rate(rate) + "  eta " + format_duration(eta_of(p, rate));
  return line;
}

std::string format_progress_line(const SweepProgress& p, std::optional<double> rate) {
  const auto failed = p.counts.count("failed") ? p.counts.at("failed") : 0;
  const auto running = p.counts.count("running") ? p.counts.at("running") : 0;
  return "sweep " + p.id + ": " + std::to_string(p.finished) + "/" + std::to_string(p.total) + " jobs finished (" +
         std::to_string(running) + " running, " + std::to_string(failed) + " failed), " + format_rate(rate) + ", eta " +
         format_duration(eta_of(p, rate));
}

}  // namespace jamflow::client
