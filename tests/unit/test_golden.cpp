// The signal core against scipy: reference values written by scripts/gen_golden.py
// (`make golden`) into tests/golden/*.json, inputs included, so no Python runs here.
//
// Relative error, everywhere in this file: max_i |ours_i − scipy_i| / max_i |scipy_i| over
// the whole compared array (complex arrays: modulus of the difference over the largest
// modulus). Every quantity must agree to kRelTol = 1e-9 in this sense. The worst relative
// error seen per quantity is printed at the end of the run.
#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/cca.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/itr.hpp"
#include "reach/core/online.hpp"
#include "reach/core/psd.hpp"

namespace {

using json = nlohmann::json;
using namespace reach::core;

constexpr double kRelTol = 1e-9;

// ---------------------------------------------------------------- loading

::testing::AssertionResult load_golden(const std::string& name, json& out) {
  const std::filesystem::path path = std::filesystem::path(REACH_GOLDEN_DIR) / name;
  std::ifstream in(path);
  if (!in)
    return ::testing::AssertionFailure()
           << "golden file " << path.string() << " is missing: `make golden` regenerates it "
           << "(runs /usr/bin/python3 scripts/gen_golden.py tests/golden; needs numpy and scipy)";
  try {
    in >> out;
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "golden file " << path.string() << " is not valid JSON (" << e.what()
                                         << "): `make golden` regenerates it";
  }
  return ::testing::AssertionSuccess();
}

Eigen::MatrixXd to_matrix(const json& j) {
  const auto rows = static_cast<Eigen::Index>(j.size());
  const auto cols = rows ? static_cast<Eigen::Index>(j.at(0).size()) : 0;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const json& row = j.at(static_cast<std::size_t>(r));
    EXPECT_EQ(static_cast<Eigen::Index>(row.size()), cols) << "ragged golden matrix";
    for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = row.at(static_cast<std::size_t>(c)).get<double>();
  }
  return m;
}

Eigen::VectorXd to_vector(const json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = j.at(static_cast<std::size_t>(i)).get<double>();
  return v;
}

Eigen::VectorXcd to_complex(const json& j) {
  const Eigen::VectorXd re = to_vector(j.at("re")), im = to_vector(j.at("im"));
  Eigen::VectorXcd v(re.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = {re(i), im(i)};
  return v;
}

// The scipy array layout of a SOS, (n_sections, 6) = [b0 b1 b2 1 a1 a2].
Sos to_sos(const json& j) {
  Sos sos;
  for (const json& row : j) {
    EXPECT_EQ(row.size(), 6u);
    EXPECT_EQ(row.at(3).get<double>(), 1.0) << "scipy SOS with a0 != 1";
    sos.push_back({row.at(0).get<double>(), row.at(1).get<double>(), row.at(2).get<double>(), row.at(4).get<double>(),
                   row.at(5).get<double>()});
  }
  return sos;
}

// Columns 0, stride, 2·stride, … of a full-length output, as stored in the golden file.
Eigen::MatrixXd every_nth_column(const Eigen::MatrixXd& y, int stride) {
  const Eigen::Index n = (y.cols() + stride - 1) / stride;
  Eigen::MatrixXd out(y.rows(), n);
  for (Eigen::Index i = 0; i < n; ++i) out.col(i) = y.col(i * stride);
  return out;
}

// ---------------------------------------------------------------- error bookkeeping

struct Worst {
  double error = 0.0;
  std::string where;
};
std::map<std::string, Worst>& worst() {
  static std::map<std::string, Worst> w;
  return w;
}

class WorstErrorReport : public ::testing::Environment {
 public:
  void TearDown() override {
    if (worst().empty()) return;
    std::cout << "[golden] worst relative error vs scipy/numpy per quantity "
                 "(max |ours - ref| / max |ref|):\n";
    for (const auto& [name, w] : worst())
      std::cout << "[golden]   " << std::left << std::setw(34) << name << std::scientific << std::setprecision(2)
                << w.error << "  (" << w.where << ")\n";
    std::cout << std::defaultfloat;
  }
};
[[maybe_unused]] ::testing::Environment* const kReport = ::testing::AddGlobalTestEnvironment(new WorstErrorReport);

template <class Derived1, class Derived2>
double rel_error(const Eigen::MatrixBase<Derived1>& ours, const Eigen::MatrixBase<Derived2>& ref) {
  const double scale = ref.cwiseAbs().maxCoeff();
  const double diff = (ours - ref).cwiseAbs().maxCoeff();
  return scale > 0.0 ? diff / scale : diff;
}

// Records and checks one comparison; `what` names the quantity, `where` the case.
template <class Derived1, class Derived2>
void expect_close(const std::string& what, const std::string& where, const Eigen::MatrixBase<Derived1>& ours,
                  const Eigen::MatrixBase<Derived2>& ref) {
  ASSERT_EQ(ours.rows(), ref.rows()) << what << " [" << where << "]";
  ASSERT_EQ(ours.cols(), ref.cols()) << what << " [" << where << "]";
  ASSERT_GT(ref.size(), 0) << what << " [" << where << "]";
  const double err = rel_error(ours, ref);
  Worst& w = worst()[what];
  if (w.where.empty() || err > w.error) w = {err, where};
  EXPECT_LE(err, kRelTol) << what << " [" << where << "]: relative error " << err;
}

void expect_close_scalar(const std::string& what, const std::string& where, double ours, double ref) {
  Eigen::VectorXd a(1), b(1);
  a << ours;
  b << ref;
  expect_close(what, where, a, b);
}

Sos our_design(const json& d) {
  const std::string kind = d.at("kind");
  const int order = d.at("order");
  const double fs = d.at("srate_hz"), f1 = d.at("f1_hz");
  if (kind == "notch") return iir_notch(f1, d.at("q").get<double>(), fs);
  if (kind == "lowpass") return butterworth(order, BandType::lowpass, fs, f1);
  if (kind == "highpass") return butterworth(order, BandType::highpass, fs, f1);
  const double f2 = d.at("f2_hz");
  if (kind == "bandpass") return butterworth(order, BandType::bandpass, fs, f1, f2);
  if (kind == "bandstop") return butterworth(order, BandType::bandstop, fs, f1, f2);
  ADD_FAILURE() << "unknown filter kind " << kind;
  return {};
}

Eigen::VectorXcd our_response(const Sos& sos, const Eigen::VectorXd& f_hz, double fs) {
  Eigen::VectorXcd h(f_hz.size());
  for (Eigen::Index i = 0; i < f_hz.size(); ++i) h(i) = frequency_response(sos, f_hz(i), fs);
  return h;
}

Eigen::MatrixXd steady_state_filter(const Sos& sos, const Eigen::MatrixXd& x) {
  StreamingFilter f(sos, static_cast<int>(x.rows()));
  f.prime(x.col(0));
  return f.process(x);
}

int count_zero_b2(const Sos& s) {
  return static_cast<int>(std::count_if(s.begin(), s.end(), [](const Biquad& q) { return q.b2 == 0.0; }));
}
int count_zero_a2(const Sos& s) {
  return static_cast<int>(std::count_if(s.begin(), s.end(), [](const Biquad& q) { return q.a2 == 0.0; }));
}

struct FilterGolden {
  json doc;
  std::map<int, Eigen::MatrixXd> inputs;  // by sampling rate
  int stride = 1;
};

::testing::AssertionResult load_filters(FilterGolden& g) {
  auto ok = load_golden("filters.json", g.doc);
  if (!ok) return ok;
  g.stride = g.doc.at("output_stride");
  for (const auto& [fs, x] : g.doc.at("inputs").items()) g.inputs[std::stoi(fs)] = to_matrix(x);
  if (g.doc.at("designs").empty()) return ::testing::AssertionFailure() << "filters.json has no designs";
  return ::testing::AssertionSuccess();
}

const Eigen::MatrixXd& input_for(const FilterGolden& g, const json& d) {
  return g.inputs.at(static_cast<int>(std::lround(d.at("srate_hz").get<double>())));
}

// ---------------------------------------------------------------- filters

TEST(Golden, Butterworth_SectionCountZeroPaddingAndPadlenMatchScipy) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const std::string name = d.at("name");
    const Sos ours = our_design(d), theirs = to_sos(d.at("sos"));
    EXPECT_EQ(static_cast<int>(ours.size()), d.at("n_sections").get<int>()) << name;
    EXPECT_EQ(count_zero_b2(ours), d.at("n_b2_zero").get<int>()) << name << ": sections with b2 = 0";
    EXPECT_EQ(count_zero_a2(ours), d.at("n_a2_zero").get<int>()) << name << ": sections with a2 = 0";
    EXPECT_EQ(default_padlen(ours), d.at("default_padlen").get<int>()) << name;
    EXPECT_EQ(default_padlen(theirs), d.at("default_padlen").get<int>()) << name << " (scipy's own SOS)";
  }
}

// The sections themselves: same pairing of poles with zeros and same order as scipy's
// zpk2sos(pairing='nearest'). Not a matter of taste: pairing the poles nearest the unit
// circle with far zeros gives sections with huge gains, whose rounding errors swamp the
// output (a 16th-order band-pass with a 1.4 Hz edge came out 1e8 times wrong that way).
// Compared per section, numerator and denominator each relative to their own max |coefficient|
// (the gain sits in the first numerator, which can be ~1e-9).
TEST(Golden, Butterworth_SectionsPairedAndOrderedAsScipy) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const std::string name = d.at("name");
    const Sos ours = our_design(d), theirs = to_sos(d.at("sos"));
    ASSERT_EQ(ours.size(), theirs.size()) << name;
    for (std::size_t k = 0; k < ours.size(); ++k) {
      const Eigen::Vector3d b_ours(ours[k].b0, ours[k].b1, ours[k].b2),
          b_theirs(theirs[k].b0, theirs[k].b1, theirs[k].b2);
      const Eigen::Vector2d a_ours(ours[k].a1, ours[k].a2), a_theirs(theirs[k].a1, theirs[k].a2);
      const std::string where = name + " section " + std::to_string(k);
      expect_close("SOS numerator (b0 b1 b2)", where, b_ours, b_theirs);
      if (a_theirs.cwiseAbs().maxCoeff() > 0.0)
        expect_close("SOS denominator (a1 a2)", where, a_ours, a_theirs);
      else
        EXPECT_EQ(a_ours, a_theirs) << where;
    }
  }
}

TEST(Golden, Butterworth_FrequencyResponseMatchesScipySosfreqz) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const double fs = d.at("srate_hz");
    const Eigen::VectorXd grid = to_vector(d.at("freqz_hz"));
    expect_close("sosfreqz (our design)", d.at("name"), our_response(our_design(d), grid, fs),
                 to_complex(d.at("freqz_h")));
    expect_close("sosfreqz (scipy SOS)", d.at("name"), our_response(to_sos(d.at("sos")), grid, fs),
                 to_complex(d.at("freqz_h")));
    expect_close_scalar("DC gain", d.at("name"), frequency_response(our_design(d), 0.0, fs).real(),
                        d.at("dc_gain").get<double>());
  }
}

TEST(Golden, Sosfilt_MatchesScipyOnMultichannelInput) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const Eigen::MatrixXd& x = input_for(g, d);
    const Eigen::MatrixXd ref = to_matrix(d.at("sosfilt"));
    expect_close("sosfilt (our design)", d.at("name"), every_nth_column(sosfilt(our_design(d), x), g.stride), ref);
    expect_close("sosfilt (scipy SOS)", d.at("name"), every_nth_column(sosfilt(to_sos(d.at("sos")), x), g.stride), ref);
  }
}

TEST(Golden, Sosfiltfilt_MatchesScipyOddPaddingDefaultPadlen) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const Eigen::MatrixXd& x = input_for(g, d);
    const Eigen::MatrixXd ref = to_matrix(d.at("sosfiltfilt"));
    expect_close("sosfiltfilt (our design)", d.at("name"), every_nth_column(sosfiltfilt(our_design(d), x), g.stride),
                 ref);
    expect_close("sosfiltfilt (scipy SOS)", d.at("name"),
                 every_nth_column(sosfiltfilt(to_sos(d.at("sos")), x), g.stride), ref);
  }
}

TEST(Golden, SosfiltZi_MatchesScipyForScipysSections) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const Eigen::MatrixXd zi = sosfilt_zi(to_sos(d.at("sos")));
    expect_close("sosfilt_zi (scipy SOS)", d.at("name"), zi, to_matrix(d.at("sosfilt_zi")));
  }
}

TEST(Golden, SteadyStateStart_MatchesScipySosfiltWithZiTimesFirstSample) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  for (const json& d : g.doc.at("designs")) {
    const std::string name = d.at("name");
    const Eigen::MatrixXd& x = input_for(g, d);
    const Eigen::MatrixXd ref = to_matrix(d.at("sosfilt_steady"));
    expect_close("steady-state start (our design)", name,
                 every_nth_column(steady_state_filter(our_design(d), x), g.stride), ref);
    expect_close("steady-state start (scipy SOS)", name,
                 every_nth_column(steady_state_filter(to_sos(d.at("sos")), x), g.stride), ref);

    // A constant input started in its own steady state stays at c·H(1) from the first sample.
    const double c = d.at("const_input");
    const Eigen::RowVectorXd ref_const = to_vector(d.at("const_response")).transpose();
    const Eigen::RowVectorXd y_const =
        steady_state_filter(our_design(d), Eigen::RowVectorXd::Constant(ref_const.size(), c));
    if (std::abs(d.at("dc_gain").get<double>()) > 1e-6) {
      expect_close("constant-input response", name, y_const, ref_const);
    } else {
      // DC is blocked: scipy's output is rounding noise around 0, so the max-abs scale of
      // the definition above is meaningless; compare on the scale of the input instead.
      EXPECT_LE(y_const.cwiseAbs().maxCoeff(), kRelTol * std::abs(c)) << name;
      EXPECT_LE(ref_const.cwiseAbs().maxCoeff(), kRelTol * std::abs(c)) << name;
    }
  }
}

TEST(Golden, OnlinePreprocessing_BandpassPlusNotchCascadeMatchesScipy) {
  FilterGolden g;
  ASSERT_TRUE(load_filters(g));
  const json& o = g.doc.at("online_preprocessing");
  OnlineDecoderParams p;  // the defaults: 4th-order 5–60 Hz band-pass, 50 Hz notch Q 35, 512 Hz
  ASSERT_EQ(p.srate_hz, o.at("srate_hz").get<double>());
  const Sos ours = online_preprocessing(p), theirs = to_sos(o.at("sos"));
  ASSERT_EQ(ours.size(), theirs.size());
  EXPECT_EQ(default_padlen(ours), o.at("default_padlen").get<int>());
  const Eigen::MatrixXd& x = g.inputs.at(512);
  expect_close("online: sosfreqz", "bp4_5_60+notch50", our_response(ours, to_vector(o.at("freqz_hz")), p.srate_hz),
               to_complex(o.at("freqz_h")));
  expect_close("online: sosfilt", "bp4_5_60+notch50", every_nth_column(sosfilt(ours, x), g.stride),
               to_matrix(o.at("sosfilt")));
  expect_close("online: sosfiltfilt", "bp4_5_60+notch50", every_nth_column(sosfiltfilt(ours, x), g.stride),
               to_matrix(o.at("sosfiltfilt")));
  const int padlen = o.at("sosfiltfilt_padlen");
  expect_close("online: sosfiltfilt, padlen 10", "bp4_5_60+notch50",
               every_nth_column(sosfiltfilt(ours, x, padlen), g.stride), to_matrix(o.at("sosfiltfilt_padlen10")));
  expect_close("online: steady-state start", "bp4_5_60+notch50",
               every_nth_column(steady_state_filter(ours, x), g.stride), to_matrix(o.at("sosfilt_steady")));
}

// ---------------------------------------------------------------- CCA

TEST(Golden, Cca_CanonicalCorrelationsMatchScipyQrSvd) {
  json doc;
  ASSERT_TRUE(load_golden("cca.json", doc));
  ASSERT_FALSE(doc.at("cases").empty());
  for (const json& c : doc.at("cases")) {
    const std::string name = c.at("name");
    const Eigen::MatrixXd x = to_matrix(c.at("x"));
    const double fs = c.at("srate_hz");
    for (const json& r : c.at("refs")) {
      const double f = r.at("f_hz");
      const int nh = r.at("n_harmonics");
      const std::string where = name + " f=" + std::to_string(f) + " Nh=" + std::to_string(nh);
      const Eigen::MatrixXd y = cca_reference(f, nh, static_cast<int>(x.cols()), fs);
      const Eigen::VectorXd ref = to_vector(r.at("rho"));
      const Eigen::VectorXd all = canonical_correlations(x, y);
      expect_close("canonical_correlations (all)", where, all, ref);
      expect_close_scalar("cca_correlation (largest)", where, cca_correlation(x, y), r.at("rho_max").get<double>());
      const CcaReferenceSet set({f}, nh, static_cast<int>(x.cols()), fs);
      expect_close_scalar("CcaReferenceSet::correlations", where, set.correlations(x)(0),
                          r.at("rho_max").get<double>());
    }
  }
}

TEST(Golden, Cca_ReferenceRowsMatchNumpy) {
  json doc;
  ASSERT_TRUE(load_golden("cca.json", doc));
  ASSERT_FALSE(doc.at("references").empty());
  for (const json& r : doc.at("references")) {
    const Eigen::MatrixXd y =
        cca_reference(r.at("f_hz").get<double>(), r.at("n_harmonics").get<int>(), r.at("n_samples").get<int>(),
                      r.at("srate_hz").get<double>(), r.at("start_sample").get<long>());
    expect_close("cca_reference", "f=" + std::to_string(r.at("f_hz").get<double>()), y, to_matrix(r.at("y")));
  }
}

// ---------------------------------------------------------------- PSD

TEST(Golden, Periodogram_AtBinsMatchesScipyPeriodogram) {
  json doc;
  ASSERT_TRUE(load_golden("psd.json", doc));
  ASSERT_FALSE(doc.at("cases").empty());
  for (const json& c : doc.at("cases")) {
    const Eigen::VectorXd x = to_vector(c.at("x"));
    const double fs = c.at("srate_hz");
    const auto& k = c.at("bin_k");
    Eigen::VectorXd ours(static_cast<Eigen::Index>(k.size()));
    for (std::size_t i = 0; i < k.size(); ++i)
      ours(static_cast<Eigen::Index>(i)) =
          periodogram_at(x, k.at(i).get<int>() * fs / static_cast<double>(x.size()), fs);
    expect_close("periodogram at bins", c.at("name"), ours, to_vector(c.at("bin_pxx")));
  }
}

TEST(Golden, Periodogram_OffBinMatchesDirectDtft) {
  json doc;
  ASSERT_TRUE(load_golden("psd.json", doc));
  for (const json& c : doc.at("cases")) {
    const Eigen::VectorXd x = to_vector(c.at("x"));
    const double fs = c.at("srate_hz");
    const Eigen::VectorXd f = to_vector(c.at("off_hz"));
    Eigen::VectorXd ours(f.size());
    for (Eigen::Index i = 0; i < f.size(); ++i) ours(i) = periodogram_at(x, f(i), fs);
    expect_close("periodogram off-bin", c.at("name"), ours, to_vector(c.at("off_pxx")));
  }
}

// ---------------------------------------------------------------- ITR

TEST(Golden, Itr_MatchesWolpawFormulaAndPublishedValues) {
  json doc;
  ASSERT_TRUE(load_golden("itr.json", doc));
  ASSERT_FALSE(doc.at("cases").empty());
  for (const json& c : doc.at("cases")) {
    const int n = c.at("n_classes");
    const double p = c.at("accuracy"), t = c.at("trial_s");
    const std::string where = "N=" + std::to_string(n) + " P=" + std::to_string(p);
    const double bits = c.at("bits_per_trial"), per_min = c.at("bits_per_min");
    if (bits == 0.0) {
      EXPECT_EQ(itr_bits_per_trial(n, p), 0.0) << where;
      EXPECT_EQ(itr_bits_per_min(n, p, t), 0.0) << where;
    } else {
      expect_close_scalar("ITR bits/trial", where, itr_bits_per_trial(n, p), bits);
      expect_close_scalar("ITR bits/min", where, itr_bits_per_min(n, p, t), per_min);
    }
  }
  for (const json& s : doc.at("published")) {
    const double got =
        itr_bits_per_min(s.at("n_classes").get<int>(), s.at("accuracy").get<double>(), s.at("trial_s").get<double>());
    EXPECT_NEAR(got, s.at("bits_per_min_2dp").get<double>(), 0.005) << s.at("subject").get<std::string>();
  }
}

}  // namespace
