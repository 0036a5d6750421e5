// A request the API refuses: the HTTP status, the field at fault, and a message for the client.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>

namespace jamflow::http {

class RequestError : public std::runtime_error {
 public:
  RequestError(int status, std::optional<std::string> field, const std::string& message)
      : std::runtime_error(message), m_status(status), m_field(std::move(field)) {}
  int status() const { return m_status; }
  const std::optional<std::string>& field() const { return m_field; }

 private:
  int m_status;
  std::optional<std::string> m_field;
};

}  // namespace jamflow::http
