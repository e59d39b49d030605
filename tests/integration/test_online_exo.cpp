// The online decoder's sums path on real EEG: every session of the shared exo data set
// (8 channels, 256 Hz, 13/17/21 Hz stimuli) streamed in 32-sample packets, as a network
// amplifier delivers them, decided every 0.5 s and compared with the QR of the same window
// filtered in one piece.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "reach/core/cca.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/online.hpp"
#include "reach/eeg/exo_dataset.hpp"
#include "test_data.hpp"

namespace {

using namespace reach::core;

TEST(OnlineExo, EverySession_SumsPathDecisionsEqualTheQrOfTheWindow) {
  REACH_REQUIRE_EXO_DATASET();
  const auto ds = reach::eeg::ExoDataset::open(reach::testing::exo_dataset_dir());
  OnlineDecoderParams p;
  p.frequencies_hz = {13.0, 17.0, 21.0};
  p.n_harmonics = 3;
  p.srate_hz = 256.0;
  p.n_channels = 8;
  double worst_rho = 0.0, worst_alpha = 0.0;
  long decisions = 0, from_sums = 0;
  for (const auto& s : ds.sessions()) {
    const reach::eeg::Recording rec = ds.load(s);
    ASSERT_EQ(rec.n_channels(), 8);
    OnlineDecoder dec(p);
    StreamingFilter whole(online_preprocessing(p), p.n_channels);
    whole.prime(rec.data.col(0));
    const Eigen::MatrixXd filtered = whole.process(rec.data);
    const CcaReferenceSet refs(p.frequencies_hz, p.n_harmonics, dec.window_samples(), p.srate_hz);
    for (Eigen::Index at = 0; at < rec.data.cols();) {
      const Eigen::Index n = std::min<Eigen::Index>(32, rec.data.cols() - at);
      dec.push(rec.data.middleCols(at, n));
      at += n;
      if (at % 128 != 0 || !dec.ready()) continue;
      const Decision d = dec.decide();
      const Eigen::MatrixXd w = filtered.middleCols(at - dec.window_samples(), dec.window_samples());
      const Eigen::VectorXd rho = refs.correlations(w);
      Eigen::Index best;
      rho.maxCoeff(&best);
      ASSERT_EQ(d.class_index, best) << s.session_id << " @" << at;
      worst_rho = std::max(worst_rho, (d.rho - rho).cwiseAbs().maxCoeff());
      const double alpha = refs.mean_psd(w, d.class_index);
      worst_alpha = std::max(worst_alpha, std::abs(d.alpha - alpha) / alpha);
      ++decisions;
    }
    from_sums += dec.windows_from_sums();
  }
  std::printf("[exo] %ld decisions over %zu sessions, %ld from block sums; worst |Δρ| %.2e, worst relative |Δα| %.2e\n",
              decisions, ds.sessions().size(), from_sums, worst_rho, worst_alpha);
  EXPECT_GT(decisions, 9000);  // 19 sessions of about 4 minutes at 2 decisions a second
  EXPECT_EQ(from_sums, decisions);  // real EEG is well-conditioned: no fallback expected
  EXPECT_LE(worst_rho, 1e-11);
  EXPECT_LE(worst_alpha, 1e-11);
}

}  // namespace
