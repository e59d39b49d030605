#pragma once
// A continuous multichannel recording and its events, as every reader returns it.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace reach::eeg {

struct Event {
  std::int64_t sample = 0;  // 0-based index of the first sample of the event
  int code = 0;             // numeric event type (file-specific, e.g. OpenViBE 32779)
  std::int64_t duration_samples = 0;
  std::string label;        // human-readable name when the format has one
};

struct Recording {
  double srate_hz = 0.0;
  std::vector<std::string> channel_names;  // n_channels
  Eigen::MatrixXd data;                    // (n_channels, n_samples), in the file's units
  std::vector<Event> events;               // sorted by sample
  std::filesystem::path source;            // the file it came from

  std::int64_t n_samples() const { return data.cols(); }
  int n_channels() const { return static_cast<int>(data.rows()); }
};

// Epoched data: one (n_channels, n_samples) matrix per trial with its class.
struct Epochs {
  double srate_hz = 0.0;
  std::vector<std::string> channel_names;
  std::vector<double> frequencies_hz;  // stimulus frequency of each class index
  std::vector<Eigen::MatrixXd> trials; // n_trials × (n_channels, n_samples)
  std::vector<int> labels;             // n_trials, class index into frequencies_hz
  std::vector<int> blocks;             // n_trials, block/session index (for folds)
};

// Throws DataError "data.non_finite" naming rec.source, the channel and the sample of the
// first NaN or infinite value, and how many there are. Readers call it before returning.
void require_finite(const Recording& rec);

// Sorts rec.events by sample (stable: events at the same sample keep their file order).
void sort_events(Recording& rec);

}  // namespace reach::eeg
