#include "reach/calib/model.hpp"

#include "reach/eeg/json_integer.hpp"

#include <fstream>
#include <utility>
#include <sstream>

#include <nlohmann/json.hpp>

namespace reach::calib {

using json = nlohmann::json;

std::vector<std::string> default_channel_names() { return {"Pz", "PO3", "POz", "PO4", "PO7", "O1", "Oz", "O2", "PO8"}; }

core::OnlineDecoderParams CalibrationModel::online_params() const {
  return core::online_params(decoder, static_cast<int>(channel_names.size()));
}

double CalibrationModel::posterior_difference(const core::Decision& decision) const {
  require_within("decision.class_index", decision.class_index, 0, static_cast<int>(decision.rho.size()) - 1);
  return brightness.posterior_difference(decision.rho(decision.class_index), decision.alpha);
}

namespace {

template <class T> T integer(const json& v, const char* name) {
  return eeg::json_integer<T>(v, name, "calibration model", "model_format");
}

json gmm_to_json(const core::GaussianMixture& g) {
  json covs = json::array();
  for (const auto& c : g.covariances()) {
    json m = json::array();
    for (Eigen::Index i = 0; i < c.rows(); ++i) {
      json row = json::array();
      for (Eigen::Index k = 0; k < c.cols(); ++k) row.push_back(c(i, k));
      m.push_back(row);
    }
    covs.push_back(m);
  }
  json means = json::array();
  for (Eigen::Index i = 0; i < g.means().rows(); ++i) {
    json row = json::array();
    for (Eigen::Index k = 0; k < g.means().cols(); ++k) row.push_back(g.means()(i, k));
    means.push_back(row);
  }
  json w = json::array();
  for (Eigen::Index i = 0; i < g.weights().size(); ++i) w.push_back(g.weights()(i));
  return {{"weights", w}, {"means", means}, {"covariances", covs}};
}

Eigen::MatrixXd matrix_from(const json& rows) {
  const auto r = static_cast<Eigen::Index>(rows.size());
  const auto c = r ? static_cast<Eigen::Index>(rows.at(0).size()) : 0;
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index i = 0; i < r; ++i) {
    if (static_cast<Eigen::Index>(rows.at(i).size()) != c) throw DataError("model_format", "ragged matrix in model");
    for (Eigen::Index k = 0; k < c; ++k) m(i, k) = rows.at(i).at(k).get<double>();
  }
  return m;
}

Eigen::VectorXd vector_from(const json& a) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(a.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = a.at(i).get<double>();
  return v;
}

core::GaussianMixture gmm_from_json(const json& j, const core::GmmParams& p) {
  std::vector<Eigen::MatrixXd> covs;
  for (const auto& c : j.at("covariances")) covs.push_back(matrix_from(c));
  return core::GaussianMixture::from_parameters(vector_from(j.at("weights")), matrix_from(j.at("means")),
                                                std::move(covs), p);
}

json row_to_json(const Eigen::RowVectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

}  // namespace

json model_to_json(const CalibrationModel& m) {
  const auto& d = m.decoder;
  json grid = json::array();
  for (const auto& c : m.grid) grid.push_back({{"K", c.n_components}, {"sigma", c.sigma}, {"acc", c.accuracy}});
  return {
      {"format_version", CalibrationModel::kFormatVersion},
      {"kind", "ssvep_reach.calibration_model"},
      {"decoder",
       {{"frequencies_hz", d.frequencies_hz},
        {"n_harmonics", d.n_harmonics},
        {"srate_hz", d.srate_hz},
        {"window_s", d.window_s},
        {"step_s", d.step_s},
        {"latency_s", d.latency_s},
        {"trial_s", d.trial_s},
        {"bandpass", {{"order", d.bandpass_order}, {"low_hz", d.bandpass_low_hz}, {"high_hz", d.bandpass_high_hz}}},
        {"notch", {{"hz", d.notch_hz}, {"q", d.notch_q}}},
        {"epoch_filter", core::to_string(d.epoch_filter)},
        {"lead_s", d.lead_s},
        {"channel_names", m.channel_names}}},
      {"brightness",
       {{"K", m.n_components},
        {"sigma", m.sigma},
        {"accuracy", m.brightness_accuracy},
        {"em",
         {{"tol", m.gmm.tol},
          {"max_iter", m.gmm.max_iter},
          {"n_init", m.gmm.n_init},
          {"reg_covar", m.gmm.reg_covar},
          {"kmeans_max_iter", m.gmm.kmeans_max_iter},
          {"seed", m.gmm.seed}}},
        {"standardiser",
         {{"mean", row_to_json(m.brightness.standardiser().mean)},
          {"scale", row_to_json(m.brightness.standardiser().scale)}}},
        {"high", gmm_to_json(m.brightness.high())},
        {"low", gmm_to_json(m.brightness.low())}}},
      {"speed",
       {{"v_low_px_s", m.v_low_px_s},
        {"v_mid_px_s", m.v_mid_px_s},
        {"v_high_px_s", m.v_high_px_s},
        {"d_m", m.d_m},
        {"v_cons_px_s", m.v_cons_px_s}}},
      {"grid", grid},
      {"provenance",
       {{"data_digest", m.provenance.data_digest},
        {"created_utc", m.provenance.created_utc},
        {"software_version", m.provenance.software_version},
        {"n_trials", m.provenance.n_trials},
        {"n_windows", m.provenance.n_windows},
        {"n_feature_windows", m.provenance.n_feature_windows}}},
  };
}

CalibrationModel model_from_json(const json& j) {
  try {
    const int version = integer<int>(j.at("format_version"), "format_version");
    if (version != CalibrationModel::kFormatVersion)
      throw DataError("model_format", "calibration model format_version " + std::to_string(version) +
                                          " is not supported (this build reads " +
                                          std::to_string(CalibrationModel::kFormatVersion) + ")");
    CalibrationModel m;
    const json& d = j.at("decoder");
    m.decoder.frequencies_hz = d.at("frequencies_hz").get<std::vector<double>>();
    m.decoder.n_harmonics = integer<int>(d.at("n_harmonics"), "n_harmonics");
    m.decoder.srate_hz = d.at("srate_hz").get<double>();
    m.decoder.window_s = d.at("window_s").get<double>();
    m.decoder.step_s = d.at("step_s").get<double>();
    m.decoder.latency_s = d.at("latency_s").get<double>();
    m.decoder.trial_s = d.at("trial_s").get<double>();
    m.decoder.bandpass_order = integer<int>(d.at("bandpass").at("order"), "order");
    m.decoder.bandpass_low_hz = d.at("bandpass").at("low_hz").get<double>();
    m.decoder.bandpass_high_hz = d.at("bandpass").at("high_hz").get<double>();
    m.decoder.notch_hz = d.at("notch").at("hz").get<double>();
    m.decoder.notch_q = d.at("notch").at("q").get<double>();
    // A model file without epoch_filter holds a model trained on zero-phase epochs.
    m.decoder.epoch_filter = core::epoch_filter_from_string(d.value("epoch_filter", std::string("zero_phase")));
    m.decoder.lead_s = d.value("lead_s", 0.0);
    m.channel_names = d.at("channel_names").get<std::vector<std::string>>();
    const json& b = j.at("brightness");
    m.n_components = integer<int>(b.at("K"), "K");
    m.sigma = b.at("sigma").get<double>();
    m.brightness_accuracy = b.at("accuracy").get<double>();
    const json& em = b.at("em");
    m.gmm.n_components = m.n_components;
    m.gmm.tol = em.at("tol").get<double>();
    m.gmm.max_iter = integer<int>(em.at("max_iter"), "max_iter");
    m.gmm.n_init = integer<int>(em.at("n_init"), "n_init");
    m.gmm.reg_covar = em.at("reg_covar").get<double>();
    m.gmm.kmeans_max_iter = integer<int>(em.at("kmeans_max_iter"), "kmeans_max_iter");
    m.gmm.seed = integer<std::uint64_t>(em.at("seed"), "seed");
    core::Standardiser s;
    s.mean = vector_from(b.at("standardiser").at("mean")).transpose();
    s.scale = vector_from(b.at("standardiser").at("scale")).transpose();
    auto high = gmm_from_json(b.at("high"), m.gmm);
    auto low = gmm_from_json(b.at("low"), m.gmm);
    if (high.n_components() != m.n_components || low.n_components() != m.n_components)
      throw DataError("model_format", "calibration model: K = " + std::to_string(m.n_components) +
                                          " but the GMMs have " + std::to_string(high.n_components()) + " and " +
                                          std::to_string(low.n_components()) + " components");
    m.brightness = core::BrightnessModel::from_parts(std::move(s), std::move(high), std::move(low));
    const json& sp = j.at("speed");
    m.v_low_px_s = sp.at("v_low_px_s").get<double>();
    m.v_mid_px_s = sp.at("v_mid_px_s").get<double>();
    m.v_high_px_s = sp.at("v_high_px_s").get<double>();
    m.d_m = sp.at("d_m").get<double>();
    m.v_cons_px_s = sp.at("v_cons_px_s").get<double>();
    (void)m.speed();  // validates σ and the speed range
    for (const auto& c : j.at("grid"))
      m.grid.push_back({integer<int>(c.at("K"), "K"), c.at("sigma").get<double>(), c.at("acc").get<double>()});
    const json& p = j.at("provenance");
    m.provenance.data_digest = p.at("data_digest").get<std::string>();
    m.provenance.created_utc = p.at("created_utc").get<std::string>();
    m.provenance.software_version = p.at("software_version").get<std::string>();
    m.provenance.n_trials = integer<int>(p.at("n_trials"), "n_trials");
    m.provenance.n_windows = integer<int>(p.at("n_windows"), "n_windows");
    m.provenance.n_feature_windows = integer<int>(p.at("n_feature_windows"), "n_feature_windows");
    return m;
  } catch (const json::exception& e) {
    throw DataError("model_format", std::string("calibration model JSON: ") + e.what());
  } catch (const InvalidArgument& e) {
    throw DataError("model_format", std::string("calibration model has invalid parameters: ") + e.what());
  } catch (const NumericalError& e) {
    throw DataError("model_format", std::string("calibration model has an unusable GMM: ") + e.what());
  }
}

void require_compatible(const CalibrationModel& m, const SourceDescription& live) {
  if (m.decoder.srate_hz != live.srate_hz)
    throw ModelMismatch("calibration model was trained at " + detail::to_text(m.decoder.srate_hz) +
                        " Hz but the live source samples at " + detail::to_text(live.srate_hz) +
                        " Hz; recalibrate with this source");
  if (m.channel_names.size() != live.channel_names.size())
    throw ModelMismatch("calibration model has " + std::to_string(m.channel_names.size()) +
                        " channels but the live source has " + std::to_string(live.channel_names.size()) +
                        "; recalibrate with this montage");
  for (std::size_t i = 0; i < m.channel_names.size(); ++i)
    if (m.channel_names[i] != live.channel_names[i])
      throw ModelMismatch("calibration model channel " + std::to_string(i) + " is '" + m.channel_names[i] +
                          "' but the live source's is '" + live.channel_names[i] + "'; recalibrate with this montage");
}

CalibrationModel load_model(const json& j, const SourceDescription& live) {
  CalibrationModel m = model_from_json(j);
  require_compatible(m, live);
  return m;
}

CalibrationModel load_model_file(const std::string& path, const SourceDescription& live) {
  std::ifstream in(path);
  if (!in) throw DataError("not_found", "cannot open calibration model '" + path + "'");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw DataError("model_format", "calibration model '" + path + "' is not JSON: " + e.what());
  }
  return load_model(j, live);
}

void save_model_file(const std::string& path, const CalibrationModel& model) {
  std::ofstream out(path);
  if (!out) throw DataError("write_failed", "cannot write calibration model '" + path + "'");
  out << model_to_json(model).dump(2) << "\n";
  if (!out) throw DataError("write_failed", "writing calibration model '" + path + "' failed");
}

}  // namespace reach::calib
