#pragma once
// The channels a decoder needs, out of what an amplifier delivers: a selection of channels by
// name, in the order given, optionally re-referenced to the mean of some channels (linked
// mastoids, a Cz reference, or the average of the selection) — the montage of a session.
// Channels, rate and events pass through otherwise; the samples stay float32.
#include <memory>
#include <string>
#include <vector>

#include "reach/eeg/source.hpp"

namespace reach::eeg {

struct Montage {
  std::vector<std::string> channels;   // empty: every channel of the source, in its order
  std::vector<std::string> reference;  // channels whose mean is subtracted; empty: none
  bool average_reference = false;      // subtract the mean of the selected channels instead
};

class MontageSource final : public Source {
public:
  // Throws InvalidArgument naming "channels" or "reference" and the missing channel (with what
  // the source has) when a name is not among the source's channels, or both references are set.
  MontageSource(std::unique_ptr<Source> inner, const Montage& montage);

  const SourceInfo& info() const override { return info_; }
  std::optional<Chunk> read(std::int64_t max_samples) override;
  bool finished() const override { return inner_->finished(); }

private:
  std::unique_ptr<Source> inner_;
  SourceInfo info_;
  std::vector<Eigen::Index> rows_, reference_rows_;
  bool average_ = false;
};

}  // namespace reach::eeg
