#pragma once
// The EEG of every calibration and session, kept as it runs: a recording in the server's own
// layout under var/recordings/ (eeg::RawRecordingWriter: flushed every second, readable after a
// crash), its row in the store, and the markers of what happened at the samples it happened.
// The marker vocabulary (proto/markers.md): the calibration's cue 0x2000 + s, flicker onset
// 0x2100 + s, rest 0x2200 (calib::protocol.hpp); the virtual subject's gaze 0x1000 + s, none
// 0x10FF, blink, muscle, lapse (eeg::virtual_subject.hpp); a gap the source left 0x0FFE; and the
// session's below.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/service/context.hpp"

namespace reach::service {

namespace marker {
inline constexpr int kSessionRunning = 0x3000;   // started or resumed
inline constexpr int kSessionPaused = 0x3001;
inline constexpr int kSessionEnded = 0x3003;     // finished, stopped, aborted or failed (the label says)
inline constexpr int kTrialStart = 0x3010;       // label: trial, attempt and targets
inline constexpr int kTrialHit = 0x3011;
inline constexpr int kTrialFailed = 0x3012;
inline constexpr int kTrialAborted = 0x3013;
inline constexpr int kTargetReached = 0x3014;    // a multi-target trial's next target
inline constexpr int kDecision = 0x3020;         // + class 0..3; label: class, d, speed
inline constexpr int kDecisionSkipped = 0x3030;
inline constexpr int kAlert = 0x3040;            // label: kind and message
}  // namespace marker

// 507 recordings.full when the recordings the store knows use max_recordings_gib or more.
void require_recording_space(ServiceContext& ctx);
// 409 recording.elsewhere (error.owner: its server and public URL) when another server's var
// directory holds the recording's files; `field` names the request field that chose it.
void require_recording_here(ServiceContext& ctx, const db::Recording& rec, const std::string& field = "");

class KeptRecording {
public:
  // Creates var/recordings/<name>.{f32,json,events.jsonl} and its row (origin "session" or
  // "calibration", format reach-f32). extra goes into its JSON.
  KeptRecording(ServiceContext& ctx, std::int64_t subject_id, const std::string& origin, const std::string& name,
                const eeg::SourceInfo& info, nlohmann::json extra);
  ~KeptRecording();  // finish()es
  KeptRecording(const KeptRecording&) = delete;
  KeptRecording& operator=(const KeptRecording&) = delete;

  std::int64_t id() const { return row_.id; }
  eeg::RawRecordingWriter& writer() { return *writer_; }
  // An event now (the sample after the last one written). Throws DataError on a failed write.
  void marker(int code, const std::string& label, std::int64_t duration_samples = 0);
  // Closes the files (extra into the JSON), hashes the samples and stores the totals; once.
  // A failure is logged, never thrown: the samples written so far stay on disk.
  void finish(const nlohmann::json& extra = nlohmann::json::object());
  // Nothing ran: the files and the row go.
  void discard();

private:
  ServiceContext& ctx_;
  db::Recording row_;
  std::unique_ptr<eeg::RawRecordingWriter> writer_;
  bool done_ = false;
};

// The files of a recording on disk (the server's own layout has three).
std::vector<std::filesystem::path> recording_files(const std::filesystem::path& var_dir, const db::Recording& r);

// At start: every recording a crash left unfinished is made readable (eeg::recover_raw) and its
// row given its totals. Returns how many were recovered.
int recover_recordings(ServiceContext& ctx);

}  // namespace reach::service
