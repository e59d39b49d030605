// The online session: its construction, and the requests other threads post to its loop (the
// loop itself: session_impl.hpp and the session_*.cpp files).
#include "reach/core/errors.hpp"
#include "reach/task/session.hpp"
#include "session_impl.hpp"

namespace reach::task {

SessionRunner::Impl::Impl(SessionConfig& c, SessionParts p, SessionObserver& o)
    : cfg(c), parts(std::move(p)), obs(o), decoder(parts.model.online_params()),
      law(core::make_velocity_law(c.method, parts.model.speed(), parts.model.v_cons_px_s)),
      mapping(c.board, sim::CursorWorkspace{c.workspace.width_px, c.workspace.height_px}) {
  eeg::ReaderLimits lim;
  lim.stall_limit_s = c.stall_s;
  reader = std::make_unique<eeg::SourceReader>(*parts.source, *parts.clock, lim);
  centre = {c.workspace.width_px / 2, c.workspace.height_px / 2};
  cursor = cursor_from = cursor_to = centre;
  diag_mm = c.board.diagonal_m() * 1000.0;
}

// ---------------------------------------------------------------------------------------------
SessionRunner::SessionRunner(SessionConfig config, SessionParts parts, SessionObserver& observer)
    : config_(std::move(config)) {
  config_.validate();
  require(parts.clock != nullptr, "parts.clock", "null", "a clock");
  require(parts.source != nullptr, "parts.source", "null", "an EEG source");
  require(parts.arm != nullptr, "parts.arm", "null", "a robot arm");
  const auto& si = parts.source->info();
  calib::require_compatible(parts.model, calib::SourceDescription{si.srate_hz, si.channel_names});
  if (config_.trials.empty())
    config_.trials = draw_targets(config_.task, config_.task.kind == TaskKind::single ? 8 : 3, config_.seed,
                                  config_.workspace);
  impl_ = std::make_unique<Impl>(config_, std::move(parts), observer);
  impl_->n_trials = static_cast<int>(config_.trials.size());
}

SessionRunner::~SessionRunner() {
  if (impl_) {
    stop();
    join();
  }
}

void SessionRunner::start() {
  if (impl_->started.exchange(true)) throw Error("task.already_started", "the session was already started");
  impl_->thread = std::thread([this] { impl_->run_guarded(); });
}

void SessionRunner::run() {
  if (impl_->started.exchange(true)) throw Error("task.already_started", "the session was already started");
  impl_->run_guarded();
}

void SessionRunner::pause(const std::string& reason) {
  {
    std::lock_guard lock(impl_->mu);
    impl_->pause_reason = reason;
  }
  impl_->req_pause.store(true);
}
void SessionRunner::resume() { impl_->req_resume.store(true); }
void SessionRunner::stop(const std::string& reason) {
  {
    std::lock_guard lock(impl_->mu);
    impl_->stop_reason = reason;
  }
  impl_->req_stop.store(true);
}

void SessionRunner::join() {
  if (impl_->thread.joinable()) impl_->thread.join();
}

SessionState SessionRunner::state() const {
  std::lock_guard lock(impl_->mu);
  return impl_->state_;
}

SessionCounts SessionRunner::counts() const {
  std::lock_guard lock(impl_->mu);
  return impl_->counts_;
}

}  // namespace reach::task
