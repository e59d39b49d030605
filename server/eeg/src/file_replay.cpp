#include "reach/eeg/file_replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "reach/core/errors.hpp"

namespace reach::eeg {

FileReplaySource::FileReplaySource(Recording recording, const Clock& clock, ReplayOptions options)
    : rec_(std::move(recording)), clock_(clock), opt_(options), t0_s_(clock.now_s()) {
  require(std::isfinite(opt_.speed) && opt_.speed >= 0.0, "speed", detail::to_text(opt_.speed),
          "0 (as fast as possible) or a finite factor > 0");
  require_within<std::int64_t>("chunk_samples", opt_.chunk_samples, 1, 1 << 20);
  require_positive("recording.srate_hz", rec_.srate_hz);
  require(rec_.n_samples() > 0 && rec_.n_channels() > 0, "recording",
          std::to_string(rec_.n_channels()) + " channels × " + std::to_string(rec_.n_samples()) +
              " samples",
          "at least one channel and one sample");
  require(rec_.channel_names.size() == static_cast<std::size_t>(rec_.n_channels()),
          "recording.channel_names", std::to_string(rec_.channel_names.size()) + " names",
          std::to_string(rec_.n_channels()) + " (one per channel)");
  std::stable_sort(rec_.events.begin(), rec_.events.end(),
                   [](const Event& a, const Event& b) { return a.sample < b.sample; });
  info_.name = "replay:" + (rec_.source.empty() ? std::string("memory") : rec_.source.filename().string());
  info_.srate_hz = rec_.srate_hz;
  info_.channel_names = rec_.channel_names;
}

std::optional<Chunk> FileReplaySource::read(std::int64_t max_samples) {
  require_positive("max_samples", max_samples);
  if (finished_) return std::nullopt;
  const std::int64_t len = rec_.n_samples();
  const double now = clock_.now_s();
  std::int64_t due = std::numeric_limits<std::int64_t>::max();
  if (opt_.speed > 0.0) {
    const double acquired = std::floor((now - t0_s_) * rec_.srate_hz * opt_.speed + 1e-9);
    due = static_cast<std::int64_t>(std::min(acquired, 9e18)) - emitted_;
  }
  const std::int64_t pos = emitted_ - pass_ * len;  // position in the recording
  const std::int64_t left = len - pos;
  const std::int64_t block = opt_.chunk_samples;
  // Whole blocks, except the tail of a pass.
  if (due < std::min({block, max_samples, left})) return std::nullopt;
  std::int64_t n = std::min({due, max_samples, left});
  if (n >= block && n < left) n -= n % block;

  Chunk c;
  c.first_sample = emitted_;
  c.data = rec_.data.middleCols(pos, n).cast<float>();
  const bool last = pos + n == len;
  const std::int64_t offset = pass_ * len;
  while (next_event_ < rec_.events.size() &&
         (last || rec_.events[next_event_].sample < pos + n)) {
    Event e = rec_.events[next_event_++];
    e.sample += offset;
    c.events.push_back(std::move(e));
  }
  emitted_ += n;
  c.timestamp_s = opt_.speed > 0.0 ? t0_s_ + static_cast<double>(emitted_) / (rec_.srate_hz * opt_.speed)
                                   : now;
  if (last) {
    if (opt_.loop) {
      ++pass_;
      next_event_ = 0;
    } else {
      finished_ = true;
    }
  }
  return c;
}

}  // namespace reach::eeg
