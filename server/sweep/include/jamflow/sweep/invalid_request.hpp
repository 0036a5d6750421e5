// A sweep request that cannot be taken: the field at fault (dotted and indexed: "phi0[2]",
// "fc_search.ci") and a message saying what is allowed. The HTTP API answers it with 400.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace jamflow::sweep {

class InvalidRequest : public std::runtime_error {
 public:
  InvalidRequest(std::optional<std::string> field, const std::string& message)
      : std::runtime_error(message), m_field(std::move(field)) {}
  const std::optional<std::string>& field() const { return m_field; }

 private:
  std::optional<std::string> m_field;
};

}  // namespace jamflow::sweep
