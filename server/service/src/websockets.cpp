// The WebSockets: a session's channel (operators and supervisors), the calibration and
// experiment progress channels (pings only), and the live EEG input of a bridge.
#include "service_impl.hpp"

#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;

void Service::Impl::add_websockets() {
  // Token: ?token=... or the subprotocol "bearer.<token>" beside "reach.v1".
  auto upgrade = [this](const net::Request& r, const std::string& kind) -> net::WsAccept {
    net::WsAccept a;
    try {
      const auto id = path_id(r);
      const bool known = kind == "session"       ? sessions->exists(id)
                         : kind == "experiment" ? experiments->exists(id)
                                                : store->calibration(id).has_value();
      const auto [token, offered_v1] = ws_credentials(r);
      const std::string who = client_address(r);
      if (token.empty()) {
        a.refusal = net::error_response(401, "auth.missing_token", "a WebSocket needs ?token= or the subprotocol bearer.<token>");
        return a;
      }
      const auto p = auth->verify(token);
      if (!p) {
        ++*auth_failures;
        if (limiter->blocked(who)) {
          a.refusal = net::error_response(429, "auth.rate_limited", "too many failed authentications from " + who);
          return a;
        }
        limiter->failed(who);
        a.refusal = net::error_response(401, "auth.invalid_token", "the token is not valid (unknown, revoked or malformed)");
        return a;
      }
      if (!known) {
        a.refusal = net::error_response(404, kind + ".not_found", "no " + kind + " with id " + std::to_string(id));
        return a;
      }
      a.accept = true;
      a.channel = kind + "/" + std::to_string(id);
      a.role = p->role;
      if (offered_v1) a.subprotocol = "reach.v1";
      a.greeting = kind == "session"       ? sessions->greeting(id, p->role)
                   : kind == "experiment" ? experiments->greeting(id, p->role)
                                          : calibrations->greeting(id, p->role);
    } catch (const ApiError& e) {
      a.accept = false;  // the greeting may refuse after the token passed
      a.refusal = error_response(to_wire(e));
    }
    return a;
  };
  auto channel_id = [](const std::shared_ptr<net::WsConnection>& c) {
    return std::stoll(c->channel().substr(c->channel().find('/') + 1));
  };
  net::WsRoute sess;
  sess.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "session"); };
  sess.on_open = [this, channel_id](const std::shared_ptr<net::WsConnection>& c) { sessions->on_open(channel_id(c), c); };
  sess.on_message = [this, channel_id](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    sessions->on_message(channel_id(c), c, text);
  };
  sess.on_close = [this, channel_id](const std::shared_ptr<net::WsConnection>& c) { sessions->on_close(channel_id(c), c); };
  server->websocket("/ws/sessions/{id}", sess);

  net::WsRoute cal;
  cal.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "calibration"); };
  cal.on_message = [](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    json reply = {{"type", "pong"}};
    try {
      const json m = json::parse(text);
      if (!m.is_object() || m.value("type", "") != "ping" || m.size() != 1)
        reply = error_message("ws.not_applicable", "a calibration channel takes only pings", "type");
    } catch (const json::exception&) {
      reply = error_message("request.malformed_json", "the message is not valid JSON", "");
    }
    c->send(wire_text(reply), net::Priority::reliable);
  };
  server->websocket("/ws/calibrations/{id}", cal);
  net::WsRoute exp;
  exp.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "experiment"); };
  exp.on_message = cal.on_message;  // only pings
  server->websocket("/ws/experiments/{id}", exp);

  // The live EEG input (proto/eeg-stream.md): admin or operator, one bridge at a time.
  net::WsRoute eeg;
  eeg.on_upgrade = [this](const net::Request& r) {
    net::WsAccept a;
    const auto [token, offered_v1] = ws_credentials(r);
    const auto p = token.empty() ? std::nullopt : auth->verify(token);
    if (!p) {
      a.refusal = net::error_response(401, token.empty() ? "auth.missing_token" : "auth.invalid_token",
                                      "the EEG stream needs an operator's token");
      return a;
    }
    if (!p->can_write()) {
      a.refusal = net::error_response(403, "auth.forbidden", "role " + p->role + " may not stream EEG");
      return a;
    }
    a.accept = true;
    a.channel = "eeg";
    a.role = p->role;
    if (offered_v1) a.subprotocol = "reach.v1";
    return a;
  };
  eeg.on_open = [this](const std::shared_ptr<net::WsConnection>& c) {
    if (!stream.connect(c->id())) {
      c->send(wire_text(error_message("stream.busy", "another bridge is streaming", "")),
              net::Priority::reliable);
      c->close(1008, "another bridge is streaming");
      return;
    }
    log.info("eeg.bridge_connected", {{"connection", c->id()}});
  };
  auto answer = [this](const std::shared_ptr<net::WsConnection>& c, const eeg::stream::Status& st) {
    if (!st.ok() && st.code != "stream.busy") sessions->on_stream_error(st.code, st.message);
    if (!st.ok())
      c->send(wire_text(error_message(st.code, st.message, "")),
              net::Priority::reliable);
  };
  eeg.on_message = [this, answer](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    const auto st = stream.on_text(c->id(), text);
    answer(c, st);
    if (st.ok()) {
      const auto info = stream.info();
      c->send(wire_text(json({{"type", "eeg.ready"}, {"srate_hz", info.srate_hz}, {"n_channels", info.channel_names.size()}})),
              net::Priority::reliable);
    }
  };
  eeg.on_binary = [this, answer](const std::shared_ptr<net::WsConnection>& c, const std::string& bytes) {
    answer(c, stream.on_binary(c->id(), bytes));
  };
  eeg.on_close = [this](const std::shared_ptr<net::WsConnection>& c) {
    stream.disconnect(c->id());
    log.info("eeg.bridge_disconnected", {{"connection", c->id()}});
  };
  server->websocket("/ws/eeg", eeg);
}

}  // namespace reach::service
