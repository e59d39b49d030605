// Behaviour of the Wolpaw information transfer rate.
#include <cmath>

#include <gtest/gtest.h>

#include "reach/core/itr.hpp"

namespace {

using namespace reach::core;

TEST(Itr, ChanceAccuracy_CarriesNoInformation) {
  for (int n : {2, 3, 4, 12, 40}) {
    EXPECT_NEAR(itr_bits_per_trial(n, 1.0 / n), 0.0, 1e-12) << n;
    EXPECT_EQ(itr_bits_per_trial(n, 0.5 / n), 0.0) << n;  // below chance: 0, never negative
    EXPECT_EQ(itr_bits_per_trial(n, 0.0), 0.0) << n;
    EXPECT_EQ(itr_bits_per_min(n, 0.0, 2.0), 0.0) << n;
  }
}

TEST(Itr, PerfectAccuracy_IsLog2NBitsAndSixtyOverTPerMinute) {
  for (int n : {2, 3, 4, 12, 40})
    for (double t : {0.5, 1.0, 4.0}) {
      EXPECT_NEAR(itr_bits_per_trial(n, 1.0), std::log2(n), 1e-12) << n;
      EXPECT_NEAR(itr_bits_per_min(n, 1.0, t), std::log2(n) * 60.0 / t, 1e-10) << n << " " << t;
    }
}

TEST(Itr, PublishedDatasetValues_S1AndS2) {
  // Kalunga et al. 2016 data set: 3 classes, 4 s trials; S1 44/48 correct, S2 22/48.
  EXPECT_NEAR(itr_bits_per_min(3, 44.0 / 48.0, 4.0), 16.32, 0.005);
  EXPECT_NEAR(itr_bits_per_min(3, 22.0 / 48.0, 4.0), 0.72, 0.005);
}

TEST(Itr, AboveChance_IncreasesWithAccuracy) {
  for (int n : {2, 4, 12}) {
    double prev = 0.0;
    for (double p = 1.0 / n + 0.01; p <= 1.0; p += 0.01) {
      const double b = itr_bits_per_trial(n, p);
      EXPECT_GT(b, prev) << n << " " << p;
      prev = b;
    }
  }
}

TEST(Itr, BinaryChoice_MatchesOneMinusEntropy) {
  for (double p : {0.6, 0.75, 0.9, 0.99}) {
    const double h = -p * std::log2(p) - (1 - p) * std::log2(1 - p);
    EXPECT_NEAR(itr_bits_per_trial(2, p), 1.0 - h, 1e-12) << p;
  }
}

TEST(Itr, BitsPerMinute_IsBitsPerTrialTimesSelectionsPerMinute) {
  EXPECT_NEAR(itr_bits_per_min(4, 0.9, 1.5), itr_bits_per_trial(4, 0.9) * 40.0, 1e-12);
  EXPECT_NEAR(itr_bits_per_min(4, 0.9, 3.0), 0.5 * itr_bits_per_min(4, 0.9, 1.5), 1e-12);
}

}  // namespace
