// What the session loops write as they run: decision steps, frame reports and events.
#include "store_impl.hpp"

namespace reach::db {

namespace {

// trial_id, k, then core::step_fields() in its order (a base member is a member of Step too).
// core::step_fields() is a function-local table, so it is ready when this one is built.
const Columns<Step> step_columns = [] {
  Columns<Step> cols = {{"trial_id", &Step::trial_id}, {"k", static_cast<int Step::*>(&core::Step::k)}};
  for (const auto& f : core::step_fields()) {
    if (f.integer) cols.push_back({f.name, static_cast<int Step::*>(f.integer)});
    else if (f.real) cols.push_back({f.name, static_cast<double Step::*>(f.real)});
    else cols.push_back({f.name, static_cast<std::vector<double> Step::*>(f.values)});
  }
  return cols;
}();

const Columns<FrameReport> frame_columns = {
    {"session_id", &FrameReport::session_id}, {"refresh_hz", &FrameReport::refresh_hz},
    {"frames", &FrameReport::frames}, {"dropped", &FrameReport::dropped},
    {"intervals_ms", &FrameReport::intervals_ms}, {"created_utc", &FrameReport::created_utc}};

const Columns<Event> event_columns = {
    {"id", &Event::id}, {"session_id", &Event::session_id}, {"level", &Event::level}, {"kind", &Event::kind},
    {"message", &Event::message}, {"data", &Event::data}, {"created_utc", &Event::created_utc}};

}  // namespace

// Several rows per INSERT: one statement (one round trip to a PostgreSQL server) per 64 steps
// rather than per step. 64 × 25 parameters stays far below either engine's limit.
void Store::Impl::insert_steps(const std::vector<Step>& steps) {
  constexpr std::size_t kRowsPerInsert = 64;
  const auto& cols = step_columns;
  static const std::string full = detail::insert_sql("steps", cols, 0, false, kRowsPerInsert);
  for (std::size_t i = 0; i < steps.size(); i += kRowsPerInsert) {
    const std::size_t n = std::min(kRowsPerInsert, steps.size() - i);
    auto u = q(n == kRowsPerInsert ? full : detail::insert_sql("steps", cols, 0, false, n), "insert_steps");
    for (std::size_t r = 0; r < n; ++r) detail::bind_row(*u, cols, steps[i + r], 0, static_cast<int>(1 + r * cols.size()));
    u->run();
  }
}

Event Store::Impl::insert_event(const Event& e, std::string_view op) {
  detail::require_one_of("level", e.level, {"info", "warning", "error"});
  Event row = e;
  row.data = detail::or_object(e.data);
  row.created_utc = utc_now();
  return insert("events", event_columns, row, op);
}

// --- steps ------------------------------------------------------------------------------------
std::vector<Step> Store::steps(std::int64_t trial_id) {
  return impl_->read([&] {
    return impl_->all_with(step_columns, "steps", "WHERE trial_id = ?1 ORDER BY k", trial_id, "steps");
  });
}

void Store::insert_steps(const std::vector<Step>& steps) {
  if (steps.empty()) return;
  impl_->write("insert_steps", [&] { impl_->insert_steps(steps); });
}

// --- frame reports ----------------------------------------------------------------------------
void Store::insert_frame_report(const FrameReport& f) {
  impl_->write("insert_frame_report", [&] {
    FrameReport row = f;
    row.intervals_ms = detail::or_object(f.intervals_ms);
    row.created_utc = utc_now();
    auto u = impl_->q(detail::insert_sql("frame_reports", frame_columns, 0, false), "insert_frame_report");
    detail::bind_row(*u, frame_columns, row, 0);
    u->run();
  });
}

std::vector<FrameReport> Store::frame_reports(std::int64_t session_id) {
  return impl_->read([&] {
    return impl_->all_with(frame_columns, "frame_reports", "WHERE session_id = ?1 ORDER BY id", session_id,
                           "frame_reports");
  });
}

// --- events -----------------------------------------------------------------------------------
Event Store::insert_event(const Event& e) {
  return impl_->write("insert_event", [&] { return impl_->insert_event(e, "insert_event"); });
}

void Store::insert_events(const std::vector<Event>& events) {
  if (events.empty()) return;
  impl_->write("insert_events", [&] {
    for (const auto& e : events) impl_->insert_event(e, "insert_events");
  });
}

Page<Event> Store::events(std::optional<std::int64_t> session_id, const PageRequest& page) {
  return impl_->list(event_columns, "events", page, "session_id", session_id);
}

}  // namespace reach::db
