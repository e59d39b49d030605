#pragma once
// A subject's trained calibration model as a value: the decoder parameters it
// was trained with, the brightness model (K, σ, both GMMs, the feature standardisation), the
// speed range, d_m and v_cons, the grid's Acc table and where it came from. It serialises to
// JSON with a format_version; loading refuses a model made for other channels or another rate.
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "reach/core/brightness.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/online.hpp"
#include "reach/core/velocity.hpp"

namespace reach::calib {

// The model does not fit the live source (channels or sampling rate differ).
class ModelMismatch : public Error {
public:
  explicit ModelMismatch(const std::string& message) : Error("calib.model_mismatch", message) {}
};

std::vector<std::string> default_channel_names();  // Pz, PO3, POz, PO4, PO7, O1, Oz, O2, PO8

struct Provenance {
  std::string data_digest;       // "fnv1a64w:<16 hex>" of the training samples, stimuli and blocks
  std::string created_utc;       // ISO 8601, e.g. 2026-12-13T19:30:00Z
  std::string software_version;  // of the program that trained it
  int n_trials = 0;
  int n_windows = 0;             // all windows scored
  int n_feature_windows = 0;     // correctly classified windows that gave a feature
};

struct CalibrationModel {
  static constexpr int kFormatVersion = 1;
  core::FeatureParams decoder;                   // frequencies, harmonics, window, filters, rate
  std::vector<std::string> channel_names = default_channel_names();
  core::GmmParams gmm;                           // EM settings (n_components = K)
  int n_components = 1;                          // K
  double sigma = 0.0;                            // σ
  core::BrightnessModel brightness;              // standardiser + GMMs (high, low)
  double v_low_px_s = 18.0, v_mid_px_s = 27.0, v_high_px_s = 36.0;
  double d_m = 0.0;                              // mean d over high-brightness calibration windows
  double v_cons_px_s = 27.0;                     // f_h(d_m), eq. 13
  double brightness_accuracy = 0.0;              // cross-validated Acc at (K, σ)
  std::vector<core::GridCell> grid;              // the Acc table
  Provenance provenance;

  core::SpeedFunction speed() const { return core::SpeedFunction(sigma, v_low_px_s, v_high_px_s); }
  // Parameters of the online decoder that produces this model's features.
  core::OnlineDecoderParams online_params() const;
  // d (eq. 7) of an online decision: ρ and α at the predicted frequency.
  double posterior_difference(const core::Decision& decision) const;
};

// What the live EEG source delivers.
struct SourceDescription {
  double srate_hz = 512.0;
  std::vector<std::string> channel_names;
};

nlohmann::json model_to_json(const CalibrationModel& model);
// Throws DataError("model_format", …) for a missing field, a wrong type or another format_version.
CalibrationModel model_from_json(const nlohmann::json& j);

// Throws ModelMismatch naming the first difference (rate, channel count, channel names in order).
void require_compatible(const CalibrationModel& model, const SourceDescription& live);

// Parse, then require_compatible with the live source.
CalibrationModel load_model(const nlohmann::json& j, const SourceDescription& live);
CalibrationModel load_model_file(const std::string& path, const SourceDescription& live);
void save_model_file(const std::string& path, const CalibrationModel& model);

}  // namespace reach::calib
