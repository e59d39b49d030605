#include "core.hpp"

#include <cctype>
#include <iostream>

#include <boost/asio/error.hpp>
#include <boost/beast/core/error.hpp>
#include <boost/beast/http/error.hpp>
#include <boost/beast/websocket/error.hpp>

#include "reach/core/errors.hpp"

namespace reach::net::detail {

std::chrono::milliseconds seconds(double s) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(s * 1000.0));
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void Core::count_status(int status) {
  std::lock_guard lk(status_mu);
  ++by_status[status];
}

void Core::log(const std::string& level, const std::string& event, const std::string& message) const noexcept {
  try {
    if (config.log) {
      config.log(level, event, message);
      return;
    }
    // One write per line, so that lines from several threads do not interleave.
    std::cerr << ("reach.net: " + level + " " + event + ": " + message + "\n");
  } catch (...) {
  }
}

void Core::fail(const beast::error_code& ec, const char* event, const char* level) const {
  namespace http = beast::http;
  namespace websocket = beast::websocket;
  if (!ec) return;
  if (ec == asio::error::operation_aborted || ec == websocket::error::closed ||
      ec == http::error::end_of_stream || ec == asio::error::eof || ec == beast::error::timeout ||
      ec == asio::error::connection_reset || ec == asio::error::broken_pipe ||
      ec == asio::error::not_connected || ec == asio::error::bad_descriptor)
    return;
  log(level, event, ec.message());
}

Response Core::guarded(const std::function<Response()>& handler) const {
  try {
    return handler();
  } catch (const reach::InvalidArgument& e) {
    return error_response(400, e.code(), e.what(), e.param());
  } catch (const reach::Error& e) {
    return error_response(500, e.code(), e.what());
  } catch (const std::exception& e) {
    log("error", "net.handler_failed", e.what());
    return error_response(500, "server.internal", "internal error");
  } catch (...) {
    log("error", "net.handler_failed", "a non-standard exception");
    return error_response(500, "server.internal", "internal error");
  }
}

}  // namespace reach::net::detail
