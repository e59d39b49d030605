#include "reach/calib/train.hpp"

#include <bit>
#include <cstdio>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

namespace reach::calib {

using json = nlohmann::json;

namespace {

// FNV-1a over 64-bit words, each word pre-mixed by the SplitMix64 finaliser so that every
// bit of a sample reaches every bit of the digest; one multiply chain per word instead of
// eight per byte keeps hashing ~1 M samples well under a millisecond.
class WordDigest {
public:
  void u64(std::uint64_t v) {
    v = (v ^ (v >> 30)) * 0xBF58476D1CE4E5B9ULL;
    v = (v ^ (v >> 27)) * 0x94D049BB133111EBULL;
    v ^= v >> 31;
    h_ = (h_ ^ v) * 0x100000001B3ULL;
  }
  std::uint64_t value() const {
    std::uint64_t z = h_;  // final avalanche: the last words also reach the low bits
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

private:
  std::uint64_t h_ = 0xCBF29CE484222325ULL;
};

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

json points(const Eigen::MatrixXd& f) {
  json a = json::array();
  for (Eigen::Index i = 0; i < f.rows(); ++i) a.push_back({f(i, 0), f(i, 1)});
  return a;
}

}  // namespace

std::string training_data_digest(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                                 const std::vector<int>& blocks) {
  WordDigest h;
  h.u64(trials.size());
  for (const auto& t : trials) {
    h.u64(static_cast<std::uint64_t>(t.rows()));
    h.u64(static_cast<std::uint64_t>(t.cols()));
    for (Eigen::Index i = 0; i < t.size(); ++i) h.u64(std::bit_cast<std::uint64_t>(t.data()[i]));
  }
  for (const int s : stimulus_indices) h.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(s)));
  for (const int b : blocks) h.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(b)));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h.value()));
  return std::string("fnv1a64w:") + buf;
}

namespace {

// What train() needs of its input before any work.
void check_train_inputs(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& blocks,
                        const TrainParams& params) {
  if (trials.empty()) throw InvalidArgument("trials", "empty", "the calibration trials (4 blocks × 8 stimuli)");
  if (blocks.size() != trials.size())
    throw InvalidArgument("blocks.size", std::to_string(blocks.size()), "one per trial (" + std::to_string(trials.size()) + ")");
  const std::set<int> distinct(blocks.begin(), blocks.end());
  if (distinct.size() < 2)
    throw InvalidArgument("blocks", std::to_string(distinct.size()) + " distinct block(s)",
                          "a protocol of at least 2 blocks (leave-one-block-out needs a held-out block)");
  for (std::size_t t = 0; t < trials.size(); ++t)
    if (static_cast<std::size_t>(trials[t].rows()) != params.channel_names.size())
      throw InvalidArgument("trials[" + std::to_string(t) + "].n_channels", std::to_string(trials[t].rows()),
                            std::to_string(params.channel_names.size()) + " (one row per channel name)");
}

// The report the operator sees: CCA accuracy per block, the grid's choice and the features.
TrainReport make_report(const core::FeatureSet& fs, const Eigen::MatrixXd& features, const std::vector<bool>& is_high,
                        int n_high, const core::GridResult& grid, const CalibrationModel& m) {
  TrainReport rep;
  std::map<int, std::pair<int, int>> per_block;  // block → (correct, total)
  int correct = 0;
  for (const auto& w : fs.windows) {
    auto& [c, n] = per_block[w.block];
    c += w.correct();
    ++n;
    correct += w.correct();
  }
  for (const auto& [b, cn] : per_block)
    rep.cca_accuracy_per_block.push_back({b, static_cast<double>(cn.first) / cn.second, cn.second});
  rep.cca_accuracy = static_cast<double>(correct) / static_cast<double>(fs.windows.size());
  rep.brightness_accuracy = grid.accuracy;
  rep.n_components = grid.n_components;
  rep.sigma = grid.sigma;
  rep.d_m = m.d_m;
  rep.v_cons_px_s = m.v_cons_px_s;
  rep.grid = grid.cells;
  rep.features_high.resize(n_high, 2);
  rep.features_low.resize(features.rows() - n_high, 2);
  for (Eigen::Index i = 0, h = 0, l = 0; i < features.rows(); ++i) {
    if (is_high[static_cast<std::size_t>(i)]) rep.features_high.row(h++) = features.row(i);
    else rep.features_low.row(l++) = features.row(i);
  }
  rep.n_windows = m.provenance.n_windows;
  rep.n_feature_windows = m.provenance.n_feature_windows;
  return rep;
}

}  // namespace

TrainResult train(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                  const std::vector<int>& blocks, const TrainParams& params) {
  check_train_inputs(trials, blocks, params);
  // Constructing the speed function checks the speed range before any work.
  const core::SpeedFunction range_check(0.0, params.v_low_px_s, params.v_high_px_s);
  (void)range_check;

  const core::FeatureSet fs = core::extract_features(trials, stimulus_indices, blocks, params.features);
  const Eigen::MatrixXd features = fs.features();
  const std::vector<bool> is_high = fs.is_high();
  const std::vector<int> feature_blocks = fs.blocks();
  const core::GridResult grid = core::grid_search(features, is_high, feature_blocks, params.grid);

  core::GmmParams gmm = params.grid.gmm;
  gmm.n_components = grid.n_components;
  core::BrightnessModel brightness(gmm);
  brightness.fit(features, is_high);

  const Eigen::VectorXd d = brightness.posterior_difference(features);
  double d_sum = 0.0;
  int n_high = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if (is_high[static_cast<std::size_t>(i)]) {
      d_sum += d(i);
      ++n_high;
    }
  TrainResult r;
  CalibrationModel& m = r.model;
  m.decoder = params.features;
  m.channel_names = params.channel_names;
  m.gmm = gmm;
  m.n_components = grid.n_components;
  m.sigma = grid.sigma;
  m.brightness = std::move(brightness);
  m.v_low_px_s = params.v_low_px_s;
  m.v_high_px_s = params.v_high_px_s;
  m.v_mid_px_s = m.speed().v_mid();
  m.d_m = d_sum / n_high;  // n_high > 0: the refit above needed high windows
  m.v_cons_px_s = core::constant_speed(m.speed(), m.d_m);
  m.brightness_accuracy = grid.accuracy;
  m.grid = grid.cells;
  m.provenance.data_digest = training_data_digest(trials, stimulus_indices, blocks);
  m.provenance.created_utc = params.created_utc.empty() ? utc_now() : params.created_utc;
  m.provenance.software_version = params.software_version.empty() ? REACH_VERSION : params.software_version;
  m.provenance.n_trials = static_cast<int>(trials.size());
  m.provenance.n_windows = static_cast<int>(fs.windows.size());
  m.provenance.n_feature_windows = static_cast<int>(features.rows());

  r.report = make_report(fs, features, is_high, n_high, grid, m);
  return r;
}

json report_to_json(const TrainReport& r) {
  json per_block = json::array();
  for (const auto& b : r.cca_accuracy_per_block)
    per_block.push_back({{"block", b.block}, {"acc", b.accuracy}, {"windows", b.n_windows}});
  json grid = json::array();
  for (const auto& c : r.grid) grid.push_back({{"K", c.n_components}, {"sigma", c.sigma}, {"acc", c.accuracy}});
  return {{"cca_accuracy", r.cca_accuracy},
          {"cca_accuracy_per_block", per_block},
          {"brightness_accuracy", r.brightness_accuracy},
          {"K", r.n_components},
          {"sigma", r.sigma},
          {"d_m", r.d_m},
          {"v_cons", r.v_cons_px_s},
          {"grid", grid},
          {"features", {{"high", points(r.features_high)}, {"low", points(r.features_low)}}},
          {"n_windows", r.n_windows},
          {"n_feature_windows", r.n_feature_windows}};
}

}  // namespace reach::calib
