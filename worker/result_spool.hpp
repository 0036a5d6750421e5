// Finished results kept on the worker's local disk until the queue acknowledged them, so that
// a result computed while the server was unreachable (or while the worker was being stopped)
// is never lost: DIR/spool/<job id>-<lease token>.json, written atomically before the first
// delivery attempt and removed once the queue answered (applied, or lease lost). A worker
// starting on the same folder delivers what an earlier run left there.
#pragma once

#include <string>
#include <vector>

#include "queue/job_queue.hpp"

namespace jamflow::worker {

struct SpooledResult {
  JobLease lease;  // job_id, token, hash and family_hash are what delivery needs
  std::string result_json;
  std::string path;  // where it is spooled
};

class ResultSpool {
 public:
  // Creates DIR/spool when missing.
  explicit ResultSpool(const std::string& data_dir);
  // Writes the result durably (atomic rename); returns the entry.
  SpooledResult keep(const JobLease& lease, const std::string& result_json);
  // Every entry present, oldest job id first; unreadable files are skipped with a log line.
  std::vector<SpooledResult> pending() const;
  void forget(const SpooledResult& entry);

 private:
  std::string m_dir;
};

}  // namespace jamflow::worker
