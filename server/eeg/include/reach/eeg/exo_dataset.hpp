#pragma once
// The continuous-recording layout of shared/data/ssvep-exo-kalunga2016 (its README):
// sessions.csv, trials.csv and eeg/<session>_eeg.f32 (little-endian float32,
// sample-major, 8 channels Oz, O1, O2, PO3, POz, PO7, PO8, PO4 at 256 Hz).
#include <filesystem>
#include <string>
#include <vector>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

struct ExoTrial {
  int trial = 0;                      // index within the session, as trials.csv (0-based)
  std::int64_t cue_index = 0;         // 0-based sample of the audio cue
  int code = 0;                       // 1 rest, 2 13 Hz, 3 21 Hz, 4 17 Hz
  std::string label;                  // "rest", "13Hz", "21Hz", "17Hz"
  double freq_hz = 0.0;               // nominal (0 for rest)
  double freq_led_measured_hz = 0.0;  // measured LED frequency (0 for rest)
};

struct ExoSession {
  std::string session_id;  // e.g. "sub-01_2012-07-06_19-02-16"
  std::string subject;     // "01".."09"
  std::filesystem::path file;  // absolute path of the .f32
  std::int64_t n_samples = 0;
  int n_channels = 0;
  double label_to_cue_s = 0.0;  // Label marker precedes the cue by this much
  double trial_spacing_s = 0.0;
  std::string note;             // free text from sessions.csv (e.g. the duplicate)
  bool duplicate = false;       // true for the session that repeats another one's samples
  std::vector<ExoTrial> trials;
};

class ExoDataset {
public:
  static constexpr double kSrateHz = 256.0;
  static const std::vector<std::string>& channel_names();  // file order

  // Reads sessions.csv and trials.csv; throws DataError naming the file and what is wrong.
  static ExoDataset open(const std::filesystem::path& dir);

  const std::filesystem::path& dir() const { return dir_; }
  const std::vector<ExoSession>& sessions() const { return sessions_; }
  std::vector<std::string> subjects() const;  // sorted, unique
  std::vector<const ExoSession*> sessions_of(const std::string& subject) const;

  // Loads the samples of one session (checks the file size against n_samples × n_channels).
  Recording load(const ExoSession& session) const;

private:
  std::filesystem::path dir_;
  std::vector<ExoSession> sessions_;
};

}  // namespace reach::eeg
