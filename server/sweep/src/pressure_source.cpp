// Selecting the pressure of each f = 0 job (static Pi or arrested dynamic P).
#include "jamflow/sweep/pressure_source.hpp"

#include <algorithm>
#include <map>
#include <tuple>

#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::sweep {

const char* pressure_source_name(PressureSource source) {
  return source == PressureSource::arrested ? "arrested" : "static";
}

std::optional<PressureSource> parse_pressure_source(const std::string& text) {
  if (text == "static") return PressureSource::static_relaxed;
  if (text == "arrested") return PressureSource::arrested;
  return std::nullopt;
}

PressureSelection select_pressure(const std::vector<JobPoint>& points, PressureSource source) {
  PressureSelection out;
  out.source = source;
  std::map<std::string, const JobPoint*> relaxed;   // by family: the job whose Pi counts
  std::map<std::string, const JobPoint*> arrested;  // by family: its arrested dynamic run
  for (const auto& p : points) {
    if (p.f != 0.0 || !p.answered()) continue;
    const bool is_static = p.stop_rule == "static";
    if (!is_static && !ended_at_the_switch(p.f, p.production_time)) {
      if (p.status == "jammed") {
        auto [it, fresh] = arrested.try_emplace(p.family_hash, &p);
        if (!fresh && p.id < it->second->id) it->second = &p;
      } else {
        out.moving.push_back(&p);
      }
    }
    if (!p.Pi) continue;
    auto [it, fresh] = relaxed.try_emplace(p.family_hash, &p);
    if (fresh) continue;
    const bool current_static = it->second->stop_rule == "static";
    if ((is_static && !current_static) || (is_static == current_static && p.id < it->second->id)) it->second = &p;
  }
  if (source == PressureSource::static_relaxed) {
    for (const auto& [family, job] : relaxed) {
      auto it = arrested.find(family);
      out.rows.push_back({job, *job->Pi, 0.0, it == arrested.end() ? nullptr : it->second});
    }
  } else {
    for (const auto& [family, job] : arrested) out.rows.push_back({job, job->P, job->P_err, job});
  }
  std::sort(out.rows.begin(), out.rows.end(), [](const PressureRow& a, const PressureRow& b) {
    return std::tuple(a.job->H, a.job->phi0, a.job->seed, a.job->id) <
           std::tuple(b.job->H, b.job->phi0, b.job->seed, b.job->id);
  });
  std::sort(out.moving.begin(), out.moving.end(), [](const JobPoint* a, const JobPoint* b) {
    return std::tuple(a->H, a->phi0, a->seed, a->id) < std::tuple(b->H, b->phi0, b->seed, b->id);
  });
  return out;
}

std::vector<analysis::PressurePoint> pressure_data(const std::vector<PressureRow>& rows) {
  std::vector<analysis::PressurePoint> out;
  out.reserve(rows.size());
  for (const auto& row : rows) out.push_back({row.job->phi0_realised, row.P, row.P_err});
  return out;
}

}  // namespace jamflow::sweep
