// Every public function of the signal core (filter, cca, psd, itr, online) refuses bad input
// with reach::InvalidArgument (code "core.invalid_argument") whose param() is the offending
// parameter and whose what() names that parameter and the value it got.
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/cca.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/itr.hpp"
#include "reach/core/online.hpp"
#include "reach/core/psd.hpp"

namespace {

using namespace reach::core;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs `expr`; it must throw reach::InvalidArgument whose param() is `want_param` and whose
// what() contains both `want_param` and `want_value`.
#define EXPECT_INVALID(expr, want_param, want_value)                                                    \
  do {                                                                                                  \
    try {                                                                                               \
      (void)(expr);                                                                                     \
      ADD_FAILURE() << #expr << " did not throw (expected InvalidArgument for " << (want_param) << ")"; \
    } catch (const reach::InvalidArgument& e) {                                                         \
      const std::string reach_what = e.what();                                                          \
      EXPECT_EQ(e.param(), std::string(want_param)) << #expr << ": " << reach_what;                     \
      EXPECT_EQ(e.code(), "core.invalid_argument") << #expr;                                            \
      EXPECT_NE(reach_what.find(want_param), std::string::npos)                                         \
          << #expr << ": message lacks the parameter: " << reach_what;                                  \
      EXPECT_NE(reach_what.find(want_value), std::string::npos)                                         \
          << #expr << ": message lacks the value " << (want_value) << ": " << reach_what;               \
    } catch (const std::exception& e) {                                                                 \
      ADD_FAILURE() << #expr << " threw something other than InvalidArgument: " << e.what();            \
    }                                                                                                   \
  } while (0)

Eigen::MatrixXd noise(int rows, int cols, unsigned seed = 1) {
  std::srand(seed);
  return Eigen::MatrixXd::Random(rows, cols);
}

Sos a_filter() { return butter_bandpass(4, 5.0, 60.0, 512.0); }  // 4 sections, padlen 27

// ---------------------------------------------------------------- filter design

TEST(Errors, Butterworth_OrderZeroOrTooHigh_NamesOrder) {
  EXPECT_INVALID(butterworth(0, BandType::lowpass, 256.0, 30.0), "order", "0");
  EXPECT_INVALID(butterworth(-3, BandType::highpass, 256.0, 30.0), "order", "-3");
  EXPECT_INVALID(butterworth(33, BandType::lowpass, 256.0, 30.0), "order", "33");
  EXPECT_INVALID(butter_bandpass(0, 5.0, 60.0, 512.0), "order", "0");
}

TEST(Errors, Butterworth_CutoffAboveNyquist_NamesF1AndValue) {
  EXPECT_INVALID(butter_lowpass(4, 200.0, 256.0), "f1_hz", "200");
  EXPECT_INVALID(butter_highpass(4, 128.0, 256.0), "f1_hz", "128");  // exactly Nyquist
  EXPECT_INVALID(butterworth(4, BandType::bandstop, 256.0, 130.0, 140.0), "f1_hz", "130");
}

TEST(Errors, Butterworth_CutoffZeroNegativeOrNaN_NamesF1) {
  EXPECT_INVALID(butter_lowpass(4, 0.0, 256.0), "f1_hz", "0");
  EXPECT_INVALID(butter_highpass(2, -5.0, 256.0), "f1_hz", "-5");
  EXPECT_INVALID(butter_lowpass(2, kNaN, 256.0), "f1_hz", "nan");
}

TEST(Errors, Butterworth_UpperEdgeAboveNyquist_NamesF2) {
  EXPECT_INVALID(butter_bandpass(4, 5.0, 300.0, 512.0), "f2_hz", "300");
  EXPECT_INVALID(butterworth(4, BandType::bandstop, 512.0, 45.0, 256.0), "f2_hz", "256");
}

TEST(Errors, Butterworth_UpperEdgeNotAboveLower_NamesF2) {
  EXPECT_INVALID(butter_bandpass(4, 20.0, 10.0, 256.0), "f2_hz", "10");
  EXPECT_INVALID(butter_bandpass(4, 20.0, 20.0, 256.0), "f2_hz", "20");
  EXPECT_INVALID(butterworth(3, BandType::bandstop, 256.0, 50.0, 45.0), "f2_hz", "45");
}

TEST(Errors, Butterworth_BadSamplingRate_NamesSrate) {
  EXPECT_INVALID(butter_lowpass(4, 30.0, 0.0), "srate_hz", "0");
  EXPECT_INVALID(butter_lowpass(4, 30.0, -256.0), "srate_hz", "-256");
  EXPECT_INVALID(butter_lowpass(4, 30.0, kInf), "srate_hz", "inf");
  EXPECT_INVALID(butter_lowpass(4, 30.0, kNaN), "srate_hz", "nan");
}

TEST(Errors, IirNotch_FrequencyAboveNyquist_NamesF0) {
  EXPECT_INVALID(iir_notch(150.0, 35.0, 256.0), "f0_hz", "150");
  EXPECT_INVALID(iir_notch(0.0, 35.0, 256.0), "f0_hz", "0");
}

TEST(Errors, IirNotch_BadQualityOrRate_NamesQOrSrate) {
  EXPECT_INVALID(iir_notch(50.0, 0.0, 256.0), "q", "0");
  EXPECT_INVALID(iir_notch(50.0, -2.0, 256.0), "q", "-2");
  EXPECT_INVALID(iir_notch(50.0, kInf, 256.0), "q", "inf");
  EXPECT_INVALID(iir_notch(50.0, 35.0, 0.0), "srate_hz", "0");
}

// ---------------------------------------------------------------- filter application

TEST(Errors, FrequencyResponse_EmptySosOrBadRate_Rejected) {
  EXPECT_INVALID(frequency_response(Sos{}, 10.0, 256.0), "sos", "0 sections");
  EXPECT_INVALID(frequency_response(a_filter(), 10.0, 0.0), "srate_hz", "0");
  EXPECT_INVALID(frequency_response(a_filter(), kNaN, 512.0), "f_hz", "nan");
}

TEST(Errors, Sosfilt_EmptySos_NamesSos) {
  EXPECT_INVALID(sosfilt(Sos{}, noise(2, 100)), "sos", "0 sections");
  EXPECT_INVALID(sosfilt_zi(Sos{}), "sos", "0 sections");
  EXPECT_INVALID(default_padlen(Sos{}), "sos", "0 sections");
  EXPECT_INVALID(sosfiltfilt(Sos{}, noise(2, 100)), "sos", "0 sections");
}

TEST(Errors, Sosfilt_NonFiniteCoefficient_NamesSos) {
  Sos bad = a_filter();
  bad[2].a1 = kNaN;
  EXPECT_INVALID(sosfilt(bad, noise(2, 100)), "sos", "section 2");
  EXPECT_INVALID(StreamingFilter(bad, 2), "sos", "section 2");
}

TEST(Errors, Sosfilt_NaNInInput_NamesX) {
  Eigen::MatrixXd x = noise(3, 200);
  x(1, 50) = kNaN;
  EXPECT_INVALID(sosfilt(a_filter(), x), "x", "NaN");
  EXPECT_INVALID(sosfiltfilt(a_filter(), x), "x", "NaN");
  x(1, 50) = -kInf;
  EXPECT_INVALID(sosfilt(a_filter(), x), "x", "inf");
}

TEST(Errors, Sosfiltfilt_SamplesNotAbovePadlen_NamesSamplesAndPadlen) {
  const Sos sos = a_filter();
  ASSERT_EQ(default_padlen(sos), 27);
  EXPECT_INVALID(sosfiltfilt(sos, noise(2, 27)), "x.n_samples", "27");
  EXPECT_INVALID(sosfiltfilt(sos, noise(2, 10)), "x.n_samples", "padlen = 27");
  EXPECT_INVALID(sosfiltfilt(sos, noise(2, 50), 50), "x.n_samples", "50");
  EXPECT_NO_THROW(sosfiltfilt(sos, noise(2, 28)));
}

TEST(Errors, StreamingFilter_BadChannelCounts_NamesParameter) {
  EXPECT_INVALID(StreamingFilter(Sos{}, 2), "sos", "0 sections");
  EXPECT_INVALID(StreamingFilter(a_filter(), 0), "n_channels", "0");
  StreamingFilter f(a_filter(), 4);
  EXPECT_INVALID(f.process(noise(3, 10)), "chunk.n_channels", "3");
  EXPECT_INVALID(f.prime(Eigen::VectorXd::Zero(5)), "first.size", "5");
}

TEST(Errors, StreamingFilter_NaNChunk_RejectedAndStateKept) {
  StreamingFilter f(a_filter(), 2), twin(a_filter(), 2);
  const Eigen::MatrixXd a = noise(2, 40, 3), b = noise(2, 40, 4);
  f.process(a);
  twin.process(a);
  Eigen::MatrixXd bad = b;
  bad(0, 7) = kNaN;
  EXPECT_INVALID(f.process(bad), "chunk", "NaN");
  Eigen::VectorXd first = Eigen::VectorXd::Zero(2);
  first(1) = kInf;
  EXPECT_INVALID(f.prime(first), "first", "NaN or inf");
  // The refused chunk left no trace in the carried state.
  EXPECT_EQ(f.process(b), twin.process(b));
}

// ---------------------------------------------------------------- CCA

TEST(Errors, CcaReference_FrequencyAboveNyquist_NamesHarmonicsTimesFrequency) {
  EXPECT_INVALID(cca_reference(30.0, 5, 256, 256.0), "n_harmonics * f_hz", "150");
  EXPECT_INVALID(cca_reference(200.0, 1, 256, 256.0), "n_harmonics * f_hz", "200");
}

TEST(Errors, CcaReference_BadArguments_NamesEach) {
  EXPECT_INVALID(cca_reference(0.0, 2, 256, 256.0), "f_hz", "0");
  EXPECT_INVALID(cca_reference(kNaN, 2, 256, 256.0), "f_hz", "nan");
  EXPECT_INVALID(cca_reference(8.0, 0, 256, 256.0), "n_harmonics", "0");
  EXPECT_INVALID(cca_reference(8.0, 2, 1, 256.0), "n_samples", "1");
  EXPECT_INVALID(cca_reference(8.0, 2, 256, 0.0), "srate_hz", "0");
  EXPECT_INVALID(cca_reference(8.0, 2, 256, kInf), "srate_hz", "inf");
}

TEST(Errors, CanonicalCorrelations_MismatchedSamples_NamesY) {
  EXPECT_INVALID(canonical_correlations(noise(4, 128), noise(2, 100)), "y.n_samples", "100");
  EXPECT_INVALID(cca_correlation(noise(4, 128), noise(2, 127)), "y.n_samples", "127");
}

TEST(Errors, CanonicalCorrelations_NaNInWindow_NamesSide) {
  Eigen::MatrixXd x = noise(4, 128), y = cca_reference(8.0, 2, 128, 256.0);
  x(2, 3) = kNaN;
  EXPECT_INVALID(canonical_correlations(x, y), "x", "NaN");
  EXPECT_INVALID(cca_correlation(x, y), "x", "NaN");
  EXPECT_INVALID(canonical_correlations(y, x), "y", "NaN");
}

TEST(Errors, CanonicalCorrelations_TooFewSamplesOrChannels_NamesSide) {
  EXPECT_INVALID(canonical_correlations(noise(4, 1), noise(2, 1)), "x", "4 x 1");
  EXPECT_INVALID(canonical_correlations(Eigen::MatrixXd(0, 64), noise(2, 64)), "x", "0 x 64");
  EXPECT_INVALID(centred_orthonormal_basis(Eigen::MatrixXd(0, 64)), "a", "0 x 64");
  Eigen::MatrixXd a = noise(3, 64);
  a(0, 0) = kInf;
  EXPECT_INVALID(centred_orthonormal_basis(a), "a", "NaN or inf");
}

TEST(Errors, CcaReferenceSet_BadConstruction_NamesParameter) {
  EXPECT_INVALID(CcaReferenceSet({}, 3, 256, 256.0), "frequencies_hz", "empty");
  EXPECT_INVALID(CcaReferenceSet({8.0}, 3, 7, 256.0), "n_samples", "7");
  EXPECT_INVALID(CcaReferenceSet({8.0}, 0, 256, 256.0), "n_harmonics", "0");
  EXPECT_INVALID(CcaReferenceSet({8.0, 40.0}, 4, 256, 256.0), "n_harmonics * f_hz", "160");
  EXPECT_INVALID(CcaReferenceSet({8.0, -1.0}, 2, 256, 256.0), "f_hz", "-1");
}

TEST(Errors, CcaReferenceSet_BadWindow_NamesParameter) {
  const CcaReferenceSet set({8.0, 10.0}, 2, 256, 256.0);
  EXPECT_INVALID(set.correlations(noise(4, 200)), "x.n_samples", "200");
  Eigen::MatrixXd x = noise(4, 256);
  x(0, 10) = kNaN;
  EXPECT_INVALID(set.correlations(x), "x", "NaN");
  EXPECT_INVALID(set.mean_psd(x, 0), "x", "NaN");
  EXPECT_INVALID(set.mean_psd(noise(4, 256), 2), "frequency_index", "2");
  EXPECT_INVALID(set.mean_psd(noise(4, 256), -1), "frequency_index", "-1");
  EXPECT_INVALID(set.mean_psd(noise(4, 100), 0), "x.n_samples", "100");
  EXPECT_INVALID(set.mean_psd(Eigen::MatrixXd(0, 256), 0), "x", "0 x 256");
}

// ---------------------------------------------------------------- PSD

TEST(Errors, Periodogram_FrequencyOutsideZeroToNyquist_NamesF) {
  const Eigen::VectorXd x = Eigen::VectorXd::Ones(64);
  EXPECT_INVALID(periodogram_at(x, 130.0, 256.0), "f_hz", "130");
  EXPECT_INVALID(periodogram_at(x, -1.0, 256.0), "f_hz", "-1");
  EXPECT_INVALID(periodogram_at(x, kNaN, 256.0), "f_hz", "nan");
  EXPECT_INVALID(mean_psd_at(noise(2, 64), 200.0, 256.0), "f_hz", "200");
}

TEST(Errors, Periodogram_BadRateEmptyOrNaN_NamesParameter) {
  EXPECT_INVALID(periodogram_at(Eigen::VectorXd::Ones(64), 10.0, 0.0), "srate_hz", "0");
  EXPECT_INVALID(periodogram_at(Eigen::VectorXd::Ones(64), 10.0, kInf), "srate_hz", "inf");
  EXPECT_INVALID(periodogram_at(Eigen::VectorXd(0), 10.0, 256.0), "x.n_samples", "0");
  Eigen::VectorXd x = Eigen::VectorXd::Ones(64);
  x(5) = kNaN;
  EXPECT_INVALID(periodogram_at(x, 10.0, 256.0), "x", "NaN");
  EXPECT_INVALID(mean_psd_at(Eigen::MatrixXd(0, 64), 10.0, 256.0), "x.n_channels", "0");
}

// ---------------------------------------------------------------- ITR

TEST(Errors, Itr_BadClassesAccuracyOrTime_NamesParameter) {
  EXPECT_INVALID(itr_bits_per_trial(1, 0.9), "n_classes", "1");
  EXPECT_INVALID(itr_bits_per_trial(0, 0.9), "n_classes", "0");
  EXPECT_INVALID(itr_bits_per_trial(4, 1.5), "accuracy", "1.5");
  EXPECT_INVALID(itr_bits_per_trial(4, -0.1), "accuracy", "-0.1");
  EXPECT_INVALID(itr_bits_per_trial(4, kNaN), "accuracy", "nan");
  EXPECT_INVALID(itr_bits_per_min(4, 0.9, 0.0), "trial_s", "0");
  EXPECT_INVALID(itr_bits_per_min(4, 0.9, -2.0), "trial_s", "-2");
  EXPECT_INVALID(itr_bits_per_min(1, 0.9, 1.0), "n_classes", "1");
}

// ---------------------------------------------------------------- online

OnlineDecoderParams good_params() { return {}; }

TEST(Errors, OnlineDecoder_BadFilterParameters_NamedByTheirOwnNames) {
  auto p = good_params();
  p.bandpass_high_hz = 300.0;
  EXPECT_INVALID(OnlineDecoder(p), "bandpass_high_hz", "300");
  EXPECT_INVALID(online_preprocessing(p), "bandpass_high_hz", "300");
  p = good_params();
  p.bandpass_high_hz = 4.0;  // below the low edge (5 Hz)
  EXPECT_INVALID(OnlineDecoder(p), "bandpass_high_hz", "4");
  p = good_params();
  p.bandpass_low_hz = 0.0;
  EXPECT_INVALID(OnlineDecoder(p), "bandpass_low_hz", "0");
  p = good_params();
  p.bandpass_order = 0;
  EXPECT_INVALID(OnlineDecoder(p), "bandpass_order", "0");
  p = good_params();
  p.notch_hz = 300.0;
  EXPECT_INVALID(OnlineDecoder(p), "notch_hz", "300");
  p = good_params();
  p.notch_hz = kNaN;
  EXPECT_INVALID(OnlineDecoder(p), "notch_hz", "nan");
  p = good_params();
  p.notch_q = 0.0;
  EXPECT_INVALID(OnlineDecoder(p), "notch_q", "0");
  p = good_params();
  p.srate_hz = 0.0;
  EXPECT_INVALID(OnlineDecoder(p), "srate_hz", "0");
}

TEST(Errors, OnlineDecoder_NotchDisabled_NeedsNoValidQ) {
  auto p = good_params();
  p.notch_hz = 0.0;
  p.notch_q = 0.0;
  EXPECT_NO_THROW(OnlineDecoder{p});
  EXPECT_EQ(online_preprocessing(p).size(), 4u);
}

TEST(Errors, OnlineDecoder_BadWindowChannelsOrFrequencies_NamesParameter) {
  auto p = good_params();
  p.window_s = 0.05;
  EXPECT_INVALID(OnlineDecoder(p), "window_s", "0.05");
  p = good_params();
  p.window_s = kNaN;
  EXPECT_INVALID(OnlineDecoder(p), "window_s", "nan");
  p = good_params();
  p.n_channels = 0;
  EXPECT_INVALID(OnlineDecoder(p), "n_channels", "0");
  p = good_params();
  p.frequencies_hz.clear();
  EXPECT_INVALID(OnlineDecoder(p), "frequencies_hz", "empty");
  p = good_params();
  p.frequencies_hz = {7.0, 60.0};  // 5 harmonics of 60 Hz = 300 Hz > 256 Hz
  EXPECT_INVALID(OnlineDecoder(p), "n_harmonics * f_hz", "300");
  p = good_params();
  p.n_harmonics = 0;
  EXPECT_INVALID(OnlineDecoder(p), "n_harmonics", "0");
}

TEST(Errors, OnlineDecoder_PushWrongChannelsOrNaN_NamesChunk) {
  OnlineDecoder d(good_params());
  EXPECT_INVALID(d.push(noise(8, 256)), "chunk.n_channels", "8");
  Eigen::MatrixXd chunk = noise(9, 256);
  chunk(4, 100) = kNaN;
  EXPECT_INVALID(d.push(chunk), "chunk", "NaN");
  EXPECT_EQ(d.samples_seen(), 0);  // nothing of a refused chunk was taken
}

TEST(Errors, OnlineDecoder_DecideBeforeWindow_ThrowsNotReady) {
  OnlineDecoder d(good_params());
  d.push(noise(9, 100));
  try {
    (void)d.decide();
    ADD_FAILURE() << "decide() before a full window did not throw";
  } catch (const reach::InvalidArgument& e) {
    ADD_FAILURE() << "not-ready is a state error, not a bad argument: " << e.what();
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "core.not_ready");
    EXPECT_NE(std::string(e.what()).find("100"), std::string::npos) << e.what();
  }
}

}  // namespace
