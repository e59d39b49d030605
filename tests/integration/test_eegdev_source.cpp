// EegdevSource through eegdev's datafile plugin on the shared GDF recording: the samples it
// acquires are the samples of the file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_writer.hpp"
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

TEST(EegdevSource, DatafilePlugin_ReadsTheGdfThisSystemWrites) {
  // A recording as the server exports it (float32 GDF 2.20, biosig_writer), replayed by eegdev.
  Recording r;
  r.srate_hz = 512.0;
  r.channel_names = {"Pz", "POz", "Oz"};
  // float32 values, as the sources deliver. Stored through a float matrix: GCC 12.2's SLP
  // vectorizer drops the float rounding of `double_elem = static_cast<float>(expr)` in this
  // loop at -O2/-O3 (measured: r.data(0, 1) kept 0.0999983333416666, not 0.0999983325600624).
  Eigen::MatrixXf f(3, 1024);
  for (Eigen::Index s = 0; s < f.cols(); ++s)
    for (Eigen::Index c = 0; c < 3; ++c) f(c, s) = static_cast<float>(10.0 * std::sin(0.01 * s * (c + 1)));
  r.data = f.cast<double>();
  const auto path = std::filesystem::temp_directory_path() / "reach_eegdev_export.gdf";
  write_gdf(r, path);
  SteadyClock clock;
  auto src = EegdevSource::open_file(path, clock);
  EXPECT_EQ(src->info().srate_hz, 512.0);
  EXPECT_EQ(src->info().channel_names, r.channel_names);
  std::int64_t got = 0;
  double worst = 0;
  const double deadline = clock.now_s() + 10.0;
  while (got < 512 && clock.now_s() < deadline && !src->finished()) {
    auto c = src->read(512 - got);
    if (!c) {
      clock.sleep_until(clock.now_s() + 0.01);
      continue;
    }
    for (Eigen::Index s = 0; s < c->data.cols(); ++s)
      for (Eigen::Index ch = 0; ch < 3; ++ch)
        worst = std::max(worst, std::abs(static_cast<double>(c->data(ch, s)) - r.data(ch, got + s)));
    got += c->n_samples();
  }
  std::filesystem::remove(path);
  EXPECT_EQ(got, 512);
  EXPECT_EQ(worst, 0.0);  // float32 in, float32 out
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
