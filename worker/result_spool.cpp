// Durable local copies of results until the queue acknowledged them (see result_spool.hpp).
#include "result_spool.hpp"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "jamflow/common/file_io.hpp"
#include "log_line.hpp"

namespace jamflow::worker {

ResultSpool::ResultSpool(const std::string& data_dir) : m_dir((std::filesystem::path(data_dir) / "spool").string()) {
  std::filesystem::create_directories(m_dir);
}

SpooledResult ResultSpool::keep(const JobLease& lease, const std::string& result_json) {
  const nlohmann::json entry = {{"job_id", lease.job_id},   {"token", lease.token},
                                {"hash", lease.hash},       {"family_hash", lease.family_hash},
                                {"attempt", lease.attempt}, {"result", nlohmann::json::parse(result_json)}};
  const std::string text = entry.dump();
  const std::string path =
      (std::filesystem::path(m_dir) / (std::to_string(lease.job_id) + "-" + lease.token + ".json")).string();
  common::write_file_atomically(path, text);
  return {lease, result_json, path};
}

std::vector<SpooledResult> ResultSpool::pending() const {
  std::vector<SpooledResult> out;
  for (const auto& file : std::filesystem::directory_iterator(m_dir)) {
    if (file.path().extension() != ".json") continue;  // skips write_file_atomically's temporaries
    try {
      const nlohmann::json entry = nlohmann::json::parse(common::read_file(file.path().string()));
      SpooledResult result;
      result.lease.job_id = entry.at("job_id").get<std::int64_t>();
      result.lease.token = entry.at("token").get<std::string>();
      result.lease.hash = entry.at("hash").get<std::string>();
      result.lease.family_hash = entry.at("family_hash").get<std::string>();
      result.lease.attempt = entry.value("attempt", 0);
      result.result_json = entry.at("result").dump();
      result.path = file.path().string();
      out.push_back(std::move(result));
    } catch (const std::exception& error) {
      log_warn("spool: skipping unreadable %s: %s", file.path().c_str(), error.what());
    }
  }
  std::sort(out.begin(), out.end(),
            [](const SpooledResult& a, const SpooledResult& b) { return a.lease.job_id < b.lease.job_id; });
  return out;
}

void ResultSpool::forget(const SpooledResult& entry) {
  std::error_code ignored;
  std::filesystem::remove(entry.path, ignored);
}

}  // namespace jamflow::worker
