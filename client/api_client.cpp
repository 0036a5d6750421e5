// HTTP transport of the CLI (cpp-httplib), with every failure turned into one line.
#include "api_client.hpp"

#include <cctype>
#include <fstream>
#include <iostream>
#include <sstream>

#include <httplib.h>

#include "jamflow/common/token_file.hpp"

namespace jamflow::client {
namespace {

std::string reason_phrase(int status) {
  switch (status) {
    case 400: return "bad request";
    case 401: return "unauthorized";
    case 403: return "forbidden";
    case 404: return "not found";
    case 405: return "method not allowed";
    case 409: return "conflict";
    case 413: return "payload too large";
    case 429: return "too many requests";
    case 500: return "internal server error";
    case 502: return "bad gateway";
    case 503: return "service unavailable";
    default: return "http " + std::to_string(status);
  }
}

std::string single_line(std::string text, std::size_t max_length = 300) {
  for (char& c : text) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  if (text.size() > max_length) text = text.substr(0, max_length) + "...";
  return text;
}

std::string transport_error(httplib::Error error) {
  switch (error) {
    case httplib::Error::Connection: return "connection refused";
    case httplib::Error::ConnectionTimeout: return "connection timed out";
    case httplib::Error::Read: return "no answer (read failed or timed out)";
    case httplib::Error::Write: return "request could not be sent";
    case httplib::Error::SSLConnection:
    case httplib::Error::SSLServerVerification: return "tls connection failed";
    default: return single_line(httplib::to_string(error));
  }
}

}  // namespace

std::string read_token_file(const std::string& path) {
  try {
    const common::TokenFile token = common::read_token_file(path);
    if (token.warning) std::cerr << "jamflow: warning: " << *token.warning << "\n";
    return token.token;
  } catch (const common::TokenFileError& e) {
    throw CliError(k_exit_usage, e.what());
  }
}

std::string url_encode(const std::string& text) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char c : text) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4U];
      out += hex[c & 15U];
    }
  }
  return out;
}

std::string describe_http_error(int status, const std::string& body) {
  std::string message = (status >= 500 ? "server error (" : "server refused the request (") + std::to_string(status) +
                        " " + reason_phrase(status) + ")";
  const auto doc = nlohmann::json::parse(body, nullptr, false);
  if (doc.is_object() && doc.contains("error") && doc["error"].is_string()) {
    message += ": " + single_line(doc["error"].get<std::string>());
    if (doc.contains("field") && doc["field"].is_string() && !doc["field"].get<std::string>().empty()) {
      message += " (field '" + doc["field"].get<std::string>() + "')";
    }
  } else if (!body.empty() && !doc.is_discarded() && doc.is_string()) {
    message += ": " + single_line(doc.get<std::string>());
  } else if (!body.empty() && doc.is_discarded()) {
    message += ": " + single_line(body, 160);
  }
  return message;
}

ApiClient::ApiClient(ServerConfig config) : m_config(std::move(config)) {
  while (!m_config.url.empty() && m_config.url.back() == '/') m_config.url.pop_back();
  const auto scheme_end = m_config.url.find("://");
  const std::string scheme = scheme_end == std::string::npos ? "" : m_config.url.substr(0, scheme_end);
  const bool has_path = scheme_end != std::string::npos && m_config.url.find('/', scheme_end + 3) != std::string::npos;
  if ((scheme != "http" && scheme != "https") || has_path || m_config.url.size() <= scheme_end + 3) {
    throw CliError(k_exit_usage, "invalid server address '" + m_config.url + "': expected http://HOST[:PORT]");
  }
}

namespace {

// Checks the transport and the status; returns the body of a 2xx answer.
const std::string& checked_body(const std::string& url, const std::string& method, const std::string& path,
                                const httplib::Result& result) {
  if (!result) {
    throw CliError(k_exit_unreachable, "cannot reach the jamflow server at " + url + " (" +
                                           transport_error(result.error()) +
                                           "); is jamflow-server running? set --server or JAMFLOW_SERVER");
  }
  const int status = result->status;
  if (status >= 400) {
    throw CliError(status >= 500 ? k_exit_server : k_exit_refused,
                   "request " + method + " " + path + ": " + describe_http_error(status, result->body));
  }
  if (status < 200 || status >= 300) {
    throw CliError(k_exit_server,
                   "request " + method + " " + path + ": unexpected http status " + std::to_string(status));
  }
  return result->body;
}

nlohmann::json handle(const std::string& url, const std::string& method, const std::string& path,
                      const httplib::Result& result) {
  const std::string& body = checked_body(url, method, path, result);
  if (body.empty()) return nullptr;
  auto doc = nlohmann::json::parse(body, nullptr, false);
  if (doc.is_discarded()) {
    throw CliError(k_exit_server, "request " + method + " " + path + ": the server's answer is not JSON");
  }
  return doc;
}

httplib::Client make_client(const ServerConfig& config) {
  httplib::Client client(config.url);
  if (!client.is_valid()) {
    throw CliError(k_exit_usage, "invalid server address '" + config.url + "': expected http://HOST[:PORT]");
  }
  client.set_connection_timeout(config.timeout_s, 0);
  client.set_read_timeout(config.timeout_s, 0);
  client.set_write_timeout(config.timeout_s, 0);
  if (config.token) client.set_bearer_token_auth(*config.token);
  return client;
}

}  // namespace

nlohmann::json ApiClient::get(const std::string& path) const {
  auto client = make_client(m_config);
  return handle(m_config.url, "GET", path, client.Get(path));
}

std::string ApiClient::get_text(const std::string& path) const {
  auto client = make_client(m_config);
  return checked_body(m_config.url, "GET", path, client.Get(path));
}

nlohmann::json ApiClient::post(const std::string& path, const nlohmann::json& body) const {
  auto client = make_client(m_config);
  return handle(m_config.url, "POST", path, client.Post(path, body.dump(), "application/json"));
}

nlohmann::json ApiClient::del(const std::string& path) const {
  auto client = make_client(m_config);
  return handle(m_config.url, "DELETE", path, client.Delete(path));
}

}  // namespace jamflow::client
