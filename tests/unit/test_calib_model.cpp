// Training a calibration model end to end on synthetic 9-channel 512 Hz SSVEP trials, the
// model as a value (exact JSON round trip, provenance) and the refusals: NaNs, too few blocks,
// a model loaded against another montage or rate.
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/calib/model.hpp"
#include "reach/calib/train.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"

namespace {

using json = nlohmann::json;
using namespace reach;
using namespace reach::calib;

struct Protocol {
  std::vector<Eigen::MatrixXd> trials;
  std::vector<int> stimuli;
  std::vector<int> blocks;
};

// n_blocks × 8 trials (one per stimulus, shuffled per block) of 7.14 s at 512 Hz, 9 channels:
// an SSVEP at the stimulus frequency (fundamental + 2nd harmonic, a different mix per
// channel, per-trial amplitude jitter), white noise, 50 Hz mains and a DC offset.
// The high-brightness stimulus has amplitude `high_amp`, the low one `low_amp`.
Protocol synthetic_protocol(std::uint64_t seed, double high_amp = 1.0, double low_amp = 0.8, int n_blocks = 4,
                            double noise_sd = 7.0) {
  constexpr double kFs = 512.0;
  const int n = static_cast<int>(std::lround(7.14 * kFs));
  const double freqs[4] = {7.0, 8.0, 9.0, 12.0};
  core::PortableRng rng(seed);
  Eigen::VectorXd gain(9), phase(9), offset(9);
  for (int c = 0; c < 9; ++c) {
    gain(c) = 0.5 + rng.uniform();
    phase(c) = 0.3 * rng.normal();
    offset(c) = 50.0 * rng.normal();
  }
  Protocol p;
  for (int b = 0; b < n_blocks; ++b) {
    std::vector<int> order{0, 1, 2, 3, 4, 5, 6, 7};
    for (int i = 7; i > 0; --i) std::swap(order[static_cast<std::size_t>(i)], order[rng.below(static_cast<std::uint64_t>(i + 1))]);
    for (const int s : order) {
      const double f = freqs[s / 2];
      const double amp = (s % 2 == 0 ? high_amp : low_amp) * (1.0 + 0.15 * rng.normal());
      const double trial_phase = 2.0 * std::numbers::pi * rng.uniform();
      Eigen::MatrixXd x(9, n);
      for (int c = 0; c < 9; ++c)
        for (int k = 0; k < n; ++k) {
          const double t = k / kFs;
          const double w = 2.0 * std::numbers::pi * f * t + trial_phase + phase(c);
          x(c, k) = offset(c) + amp * gain(c) * (std::sin(w) + 0.4 * std::sin(2.0 * w + 0.5)) +
                    noise_sd * rng.normal() + 2.0 * std::sin(2.0 * std::numbers::pi * 50.0 * t);
        }
      p.trials.push_back(std::move(x));
      p.stimuli.push_back(s);
      p.blocks.push_back(b + 1);
    }
  }
  return p;
}

TrainParams fixed_params() {
  TrainParams tp;
  tp.created_utc = "2026-12-13T00:00:00Z";
  return tp;
}

const TrainResult& trained() {
  static const TrainResult r = [] {
    const Protocol p = synthetic_protocol(2023);
    return train(p.trials, p.stimuli, p.blocks, fixed_params());
  }();
  return r;
}

TEST(CalibTrain, SyntheticSsvepTrainsEndToEnd) {
  const TrainResult& r = trained();
  const TrainReport& rep = r.report;
  std::cout << "[calib] synthetic: CCA accuracy " << rep.cca_accuracy << ", brightness accuracy "
            << rep.brightness_accuracy << " at K=" << rep.n_components << ", sigma=" << rep.sigma
            << ", d_m=" << rep.d_m << ", v_cons=" << rep.v_cons_px_s << " px/s, " << rep.n_feature_windows << "/"
            << rep.n_windows << " windows\n";
  EXPECT_EQ(rep.n_windows, 32 * 13);
  EXPECT_GT(rep.cca_accuracy, 0.8);
  EXPECT_LE(rep.cca_accuracy, 1.0);
  ASSERT_EQ(rep.cca_accuracy_per_block.size(), 4u);
  for (const auto& b : rep.cca_accuracy_per_block) {
    EXPECT_EQ(b.n_windows, 8 * 13);
    EXPECT_GE(b.accuracy, 0.0);
    EXPECT_LE(b.accuracy, 1.0);
  }
  EXPECT_GT(rep.brightness_accuracy, 0.6);  // amplitude 1.0 vs 0.8
  EXPECT_EQ(rep.grid.size(), 44u);
  EXPECT_EQ(rep.features_high.rows() + rep.features_low.rows(), rep.n_feature_windows);
  EXPECT_GT(rep.d_m, rep.sigma);  // high windows lean towards "high"
  EXPECT_GT(rep.v_cons_px_s, 27.0);
  EXPECT_LE(rep.v_cons_px_s, 36.0);
  EXPECT_DOUBLE_EQ(rep.v_cons_px_s, core::constant_speed(r.model.speed(), rep.d_m));
  // The brighter stimulus gives the larger PSD on average (the effect the model learns).
  EXPECT_GT(rep.features_high.col(1).mean(), rep.features_low.col(1).mean());
}

TEST(CalibTrain, ReportJsonHasTheIssueKeys) {
  const json j = report_to_json(trained().report);
  for (const char* key : {"cca_accuracy", "brightness_accuracy", "K", "sigma", "d_m", "v_cons", "grid", "features"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j.at("grid").size(), 44u);
  EXPECT_EQ(j.at("grid").at(0).at("K"), 1);
  EXPECT_DOUBLE_EQ(j.at("grid").at(0).at("sigma").get<double>(), -0.5);
  EXPECT_TRUE(j.at("grid").at(0).contains("acc"));
  EXPECT_EQ(j.at("features").at("high").at(0).size(), 2u);
  EXPECT_TRUE(j.at("features").contains("low"));
  for (const auto& c : j.at("grid")) {
    EXPECT_GE(c.at("acc").get<double>(), 0.0);
    EXPECT_LE(c.at("acc").get<double>(), 1.0);
  }
}

TEST(CalibTrain, NoBrightnessEffectGivesChanceBrightnessAccuracy) {
  const Protocol p = synthetic_protocol(77, 0.8, 0.8);
  const TrainResult r = train(p.trials, p.stimuli, p.blocks, fixed_params());
  std::cout << "[calib] no brightness effect: brightness accuracy " << r.report.brightness_accuracy << "\n";
  EXPECT_LT(r.report.brightness_accuracy, 0.65);
  EXPECT_GT(r.report.brightness_accuracy, 0.4);
}

TEST(CalibTrain, SameDataGiveTheSameModelBitForBit) {
  const Protocol p = synthetic_protocol(2023);
  const TrainResult again = train(p.trials, p.stimuli, p.blocks, fixed_params());
  EXPECT_EQ(model_to_json(again.model), model_to_json(trained().model));
}

TEST(CalibModel, JsonRoundTripIsExact) {
  const CalibrationModel& m = trained().model;
  const json j = model_to_json(m);
  EXPECT_EQ(j.at("format_version"), CalibrationModel::kFormatVersion);
  const CalibrationModel back = model_from_json(json::parse(j.dump()));
  EXPECT_EQ(model_to_json(back), j);
  EXPECT_EQ(back.sigma, m.sigma);
  EXPECT_EQ(back.d_m, m.d_m);
  EXPECT_EQ(back.v_cons_px_s, m.v_cons_px_s);
  EXPECT_EQ(back.brightness.high().means(), m.brightness.high().means());
  EXPECT_EQ(back.brightness.low().covariances()[0], m.brightness.low().covariances()[0]);
  const Eigen::MatrixXd f = trained().report.features_low;
  EXPECT_EQ(back.brightness.posterior_difference(f), m.brightness.posterior_difference(f));
}

TEST(CalibModel, EpochFilterIsKept_AndOlderModelsReadAsZeroPhase) {
  const json j = model_to_json(trained().model);
  EXPECT_EQ(j.at("decoder").at("epoch_filter"), "causal");
  json old = j;
  old["decoder"].erase("epoch_filter");
  old["decoder"].erase("lead_s");
  const CalibrationModel back = model_from_json(old);
  EXPECT_EQ(back.decoder.epoch_filter, reach::core::EpochFilter::zero_phase);
  EXPECT_EQ(back.decoder.lead_s, 0.0);
  json bad = j;
  bad["decoder"]["epoch_filter"] = "acausal";
  EXPECT_THROW(model_from_json(bad), DataError);
}

TEST(CalibModel, ProvenanceNamesTheData) {
  const CalibrationModel& m = trained().model;
  EXPECT_EQ(m.provenance.data_digest.rfind("fnv1a64w:", 0), 0u);
  EXPECT_EQ(m.provenance.data_digest.size(), 9u + 16u);
  EXPECT_EQ(m.provenance.created_utc, "2026-12-13T00:00:00Z");
  EXPECT_FALSE(m.provenance.software_version.empty());
  Protocol p = synthetic_protocol(2023);
  EXPECT_EQ(training_data_digest(p.trials, p.stimuli, p.blocks), m.provenance.data_digest);
  p.trials[5](3, 100) += 1e-9;
  EXPECT_NE(training_data_digest(p.trials, p.stimuli, p.blocks), m.provenance.data_digest);
}

TEST(CalibModel, LoadingRefusesAnotherRateOrMontage) {
  const json j = model_to_json(trained().model);
  SourceDescription live{512.0, default_channel_names()};
  EXPECT_NO_THROW(load_model(j, live));
  live.srate_hz = 256.0;
  try {
    load_model(j, live);
    FAIL() << "no error";
  } catch (const ModelMismatch& e) {
    EXPECT_EQ(e.code(), "calib.model_mismatch");
    EXPECT_NE(std::string(e.what()).find("256 Hz"), std::string::npos) << e.what();
  }
  live = {512.0, default_channel_names()};
  live.channel_names.pop_back();
  EXPECT_THROW(load_model(j, live), ModelMismatch);
  live = {512.0, default_channel_names()};
  std::swap(live.channel_names[0], live.channel_names[1]);
  try {
    load_model(j, live);
    FAIL() << "no error";
  } catch (const ModelMismatch& e) {
    EXPECT_NE(std::string(e.what()).find("'Pz'"), std::string::npos) << e.what();
  }
}

TEST(CalibModel, OtherFormatVersionIsRefused) {
  json j = model_to_json(trained().model);
  j["format_version"] = 99;
  EXPECT_THROW(model_from_json(j), DataError);
  json k = model_to_json(trained().model);
  k["brightness"].erase("high");
  EXPECT_THROW(model_from_json(k), DataError);
}

// Found by fuzz_model_json: get<int>() of 1e300 is undefined behaviour, and of 2.5 or of -1 for
// the uint64 seed silently something else. Every integer field must be a JSON integer in range.
TEST(CalibModel, NonIntegerOrOutOfRangeCounts_AreFormatErrors) {
  const json good = model_to_json(trained().model);
  const std::vector<std::pair<json::json_pointer, json>> cases = {
      {json::json_pointer("/format_version"), 1e300},      {json::json_pointer("/decoder/n_harmonics"), 2.5},
      {json::json_pointer("/decoder/n_harmonics"), 1e300}, {json::json_pointer("/brightness/K"), -1e20},
      {json::json_pointer("/brightness/em/seed"), -1},     {json::json_pointer("/provenance/n_trials"), 4294967296LL}};
  for (const auto& [where, value] : cases) {
    json j = good;
    j[where] = value;
    try {
      model_from_json(j);
      ADD_FAILURE() << where.to_string() << " = " << value.dump() << " accepted";
    } catch (const DataError& e) {
      EXPECT_EQ(e.code(), "data.model_format") << where.to_string();
    }
  }
  EXPECT_NO_THROW(model_from_json(good));
}

TEST(CalibModel, OnlineDecisionGivesPosteriorDifference) {
  const CalibrationModel& m = trained().model;
  core::Decision dec;
  dec.class_index = 2;
  dec.rho = Eigen::Vector4d(0.1, 0.2, trained().report.features_high(0, 0), 0.1);
  dec.alpha = trained().report.features_high(0, 1);
  EXPECT_EQ(m.posterior_difference(dec),
            m.brightness.posterior_difference(trained().report.features_high(0, 0), trained().report.features_high(0, 1)));
  EXPECT_EQ(m.online_params().n_channels, 9);
  EXPECT_EQ(m.online_params().window_s, 1.0);
}

TEST(CalibTrain, NaNInARecordingIsRefusedNamingTheSample) {
  Protocol p = synthetic_protocol(5, 1.0, 0.6, 2);
  p.trials[3](4, 1000) = std::numeric_limits<double>::quiet_NaN();
  try {
    train(p.trials, p.stimuli, p.blocks, fixed_params());
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.param(), "trials[3]");
    EXPECT_NE(std::string(e.what()).find("NaN at channel 4, sample 1000"), std::string::npos) << e.what();
  }
}

TEST(CalibTrain, FewerThanTwoBlocksIsRefused) {
  const Protocol p = synthetic_protocol(5, 1.0, 0.6, 1);
  try {
    train(p.trials, p.stimuli, p.blocks, fixed_params());
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.param(), "blocks");
    EXPECT_NE(std::string(e.what()).find("at least 2 blocks"), std::string::npos) << e.what();
  }
}

TEST(CalibTrain, WrongChannelCountOrStimulusIsRefused) {
  Protocol p = synthetic_protocol(5, 1.0, 0.6, 2);
  TrainParams tp = fixed_params();
  tp.channel_names.pop_back();
  EXPECT_THROW(train(p.trials, p.stimuli, p.blocks, tp), InvalidArgument);
  p.stimuli[0] = 8;
  EXPECT_THROW(train(p.trials, p.stimuli, p.blocks, fixed_params()), InvalidArgument);
}

TEST(CalibTrain, TooFewWindowsForKIsRefusedNamingTheClass) {
  // Two blocks with 2 s trials: each fold trains on 3 windows per trial and class → too few for K = 4.
  Protocol p = synthetic_protocol(5, 1.0, 0.6, 2);
  for (auto& t : p.trials) t = t.leftCols(static_cast<Eigen::Index>(std::lround(1.64 * 512))).eval();
  try {
    train(p.trials, p.stimuli, p.blocks, fixed_params());
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("brightness windows"), std::string::npos) << e.what();
  }
}

}  // namespace
