// GDF written through libbiosig and read back through the reader the service uses: samples,
// channel names, rate and events survive exactly.
#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/biosig_writer.hpp"
#include "test_util.hpp"

namespace {

using namespace reach;
using namespace reach::eeg;

Recording sample_recording() {
  Recording r;
  r.srate_hz = 512.0;
  r.channel_names = {"Pz", "POz", "Oz"};
  // float32 values, as every source of the system delivers.
  r.data = (reach::testing::gaussian(3, 5 * 512 + 37, 5) * 7.5).cast<float>().cast<double>();
  r.events = {{0, 0x2003, 1024, ""}, {1024, 0x2103, 3584, ""}, {2000, 33024, 0, ""}, {5 * 512 + 36, 65535, 0, ""}};
  return r;
}

TEST(GdfWriter, WriteThenRead_GivesTheSamplesNamesRateAndEventsExactly) {
  const reach::testing::TempDir dir("reach_gdf");
  const Recording r = sample_recording();
  write_gdf(r, dir / "rec.gdf", {"S07", "calibration 3", "uV"});
  const Recording back = read_biosig(dir / "rec.gdf");
  EXPECT_EQ(back.srate_hz, r.srate_hz);
  EXPECT_EQ(back.channel_names, r.channel_names);
  ASSERT_EQ(back.data.rows(), r.data.rows());
  ASSERT_EQ(back.data.cols(), r.data.cols());
  EXPECT_EQ((back.data - r.data).cwiseAbs().maxCoeff(), 0.0);
  ASSERT_EQ(back.events.size(), r.events.size());
  for (std::size_t i = 0; i < r.events.size(); ++i) {
    EXPECT_EQ(back.events[i].sample, r.events[i].sample) << i;
    EXPECT_EQ(back.events[i].code, r.events[i].code) << i;
    EXPECT_EQ(back.events[i].duration_samples, r.events[i].duration_samples) << i;
  }
}

TEST(GdfWriter, WhatGdfCannotHold_IsRefusedByName) {
  const reach::testing::TempDir dir("reach_gdf_bad");
  Recording r = sample_recording();
  r.events.push_back({10, 70000, 0, ""});
  EXPECT_THROW(write_gdf(r, dir / "a.gdf"), InvalidArgument);
  r = sample_recording();
  r.channel_names.pop_back();
  EXPECT_THROW(write_gdf(r, dir / "b.gdf"), InvalidArgument);
  r = sample_recording();
  EXPECT_THROW(write_gdf(r, dir / "c.gdf", {"", "", "furlong"}), InvalidArgument);
  const std::string why = reach::testing::error_of<DataError>([&] { write_gdf(sample_recording(), dir / "no" / "such" / "d.gdf"); },
                                                              "data.write_failed");
  EXPECT_NE(why.find("d.gdf"), std::string::npos) << why;
}

}  // namespace
