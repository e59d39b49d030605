// EegdevSource through eegdev's datafile plugin on the shared GDF recording: the samples it
// acquires are the samples of the file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/eeg/eegdev_source.hpp"
#include "test_data.hpp"

namespace {

using namespace reach::eeg;

TEST(EegdevSource, DatafilePlugin_DeliversTheSamplesOfTheGdfFile) {
  REACH_REQUIRE_EXO_DATASET();
  const auto dir = reach::testing::exo_dataset_dir();
  SteadyClock clock;
  auto src = EegdevSource::open_file(dir / "original" / "sub-01_2012-07-06_19-02-16.gdf", clock);
  EXPECT_EQ(src->info().srate_hz, 256.0);
  ASSERT_EQ(src->info().channel_names.size(), 8u);

  // The .f32 copy holds the same samples (GDF µV as float32; see test_exo_data).
  const std::int64_t n = 512;  // the plugin paces the file in real time: 2 s
  std::vector<float> f32(static_cast<std::size_t>(n * 8));
  std::ifstream in(dir / "eeg" / "sub-01_2012-07-06_19-02-16_eeg.f32", std::ios::binary);
  in.read(reinterpret_cast<char*>(f32.data()), static_cast<std::streamsize>(f32.size() * sizeof(float)));

  std::int64_t got = 0;
  double worst_ulps = 0;  // xdffileio scales the GDF integers in float, biosig in double
  const double deadline = clock.now_s() + 30.0;  // the plugin may pace the file in real time
  while (got < n && clock.now_s() < deadline && !src->finished()) {
    auto c = src->read(n - got);
    if (!c) {
      clock.sleep_until(clock.now_s() + 0.01);
      continue;
    }
    ASSERT_EQ(c->first_sample, got) << "samples must be contiguous";
    for (Eigen::Index s = 0; s < c->data.cols(); ++s)
      for (Eigen::Index ch = 0; ch < 8; ++ch) {
        const float a = c->data(ch, s), b = f32[static_cast<std::size_t>((got + s) * 8 + ch)];
        const double ulp = std::max(std::abs(b) * 1.1920929e-7, 1e-12);  // float32 spacing at b
        worst_ulps = std::max(worst_ulps, std::abs(static_cast<double>(a) - b) / ulp);
      }
    got += c->n_samples();
  }
  EXPECT_EQ(got, n);
  std::printf("eegdev datafile vs .f32: worst difference %.2f float32 steps\n", worst_ulps);
  EXPECT_LE(worst_ulps, 4.0);
}

TEST(EegdevSource, UnknownDevice_IsAnErrorNamingIt) {
  SteadyClock clock;
  try {
    EegdevSource src("no-such-device", clock);
    FAIL() << "opened a device that does not exist";
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "source.open_failed");
    EXPECT_NE(std::string(e.what()).find("no-such-device"), std::string::npos) << e.what();
  }
  EXPECT_THROW(EegdevSource::open_file("/nonexistent/x.gdf", clock), reach::DataError);
}

}  // namespace
