// The montage of an amplifier's channels: selection by name, re-referencing, named refusals.
#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/eeg/montage_source.hpp"

namespace {

using namespace reach::eeg;

// Four channels whose values say which channel and sample they are: c·100 + s.
class Counting final : public Source {
public:
  Counting() { info_ = {"counting", 512.0, {"Cz", "O1", "Oz", "M1"}, "uV"}; }
  const SourceInfo& info() const override { return info_; }
  std::optional<Chunk> read(std::int64_t max_samples) override {
    Chunk c;
    c.first_sample = next_;
    c.data.resize(4, max_samples);
    for (Eigen::Index s = 0; s < max_samples; ++s)
      for (Eigen::Index ch = 0; ch < 4; ++ch) c.data(ch, s) = static_cast<float>(ch * 100 + next_ + s);
    c.events.push_back({next_, 7, 0, "marker"});
    next_ += max_samples;
    return c;
  }
  bool finished() const override { return false; }

private:
  SourceInfo info_;
  std::int64_t next_ = 0;
};

TEST(MontageSource, SelectsChannelsByNameInTheGivenOrder_EventsPassThrough) {
  MontageSource m(std::make_unique<Counting>(), {{"Oz", "O1"}, {}, false});
  EXPECT_EQ(m.info().channel_names, (std::vector<std::string>{"Oz", "O1"}));
  EXPECT_EQ(m.info().srate_hz, 512.0);
  const auto c = m.read(3);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->data.rows(), 2);
  EXPECT_EQ(c->data(0, 2), 202.0f);  // Oz, sample 2
  EXPECT_EQ(c->data(1, 0), 100.0f);  // O1, sample 0
  ASSERT_EQ(c->events.size(), 1u);
  EXPECT_EQ(c->events[0].code, 7);
}

TEST(MontageSource, ReferencesToTheMeanOfGivenChannels_OrToTheAverage) {
  MontageSource linked(std::make_unique<Counting>(), {{"O1", "Oz"}, {"Cz", "M1"}, false});
  auto c = linked.read(2);
  // mean(Cz, M1) = (0 + s + 300 + s) / 2 = 150 + s
  EXPECT_EQ(c->data(0, 1), 101.0f - 151.0f);
  EXPECT_EQ(c->data(1, 1), 201.0f - 151.0f);
  MontageSource average(std::make_unique<Counting>(), {{"O1", "Oz"}, {}, true});
  c = average.read(1);
  EXPECT_EQ(c->data(0, 0), -50.0f);
  EXPECT_EQ(c->data(1, 0), 50.0f);
  EXPECT_NE(linked.info().name.find("reference Cz+M1"), std::string::npos) << linked.info().name;
}

TEST(MontageSource, UnknownChannels_AreRefusedByName) {
  try {
    MontageSource m(std::make_unique<Counting>(), {{"Oz", "PO8"}, {}, false});
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "channels");
    EXPECT_NE(std::string(e.what()).find("PO8"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Cz, O1, Oz, M1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MontageSource(std::make_unique<Counting>(), {{}, {"A2"}, false}), reach::InvalidArgument);
  EXPECT_THROW(MontageSource(std::make_unique<Counting>(), {{}, {"M1"}, true}), reach::InvalidArgument);
}

}  // namespace
