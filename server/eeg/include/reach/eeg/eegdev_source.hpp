#pragma once
// Hardware (and file) acquisition through Debian's libeegdev: BioSemi, g.tec and the other
// devices its plugins support, behind the Source interface. Built when libeegdev is present
// (REACH_HAVE_EEGDEV); its `datafile` plugin serves any file xdffileio reads (GDF, BDF, EDF),
// which is how it is tested without an amplifier.
#include <filesystem>
#include <memory>
#include <string>

#include "reach/eeg/source.hpp"

namespace reach::eeg {

class EegdevSource final : public Source {
public:
  // devstring: eegdev's "device|option|value|…", e.g. "biosemi" or "datafile|path|/x/a.gdf".
  // Throws Error("source.open_failed") naming the device string and eegdev's reason.
  EegdevSource(const std::string& devstring, const Clock& clock);
  // The datafile plugin on `path`. eegdev's option parser rejects some characters (e.g. '-') in
  // values, so such a path is reached through a symbolic link with a plain name.
  static std::unique_ptr<EegdevSource> open_file(const std::filesystem::path& path, const Clock& clock);
  ~EegdevSource() override;
  EegdevSource(const EegdevSource&) = delete;
  EegdevSource& operator=(const EegdevSource&) = delete;

  const SourceInfo& info() const override { return info_; }
  // What the device has acquired, at most max_samples; nullopt when nothing is there yet.
  std::optional<Chunk> read(std::int64_t max_samples) override;
  bool finished() const override { return finished_; }

private:
  struct Device;
  std::unique_ptr<Device> dev_;
  SourceInfo info_;
  const Clock& clock_;
  std::int64_t next_ = 0;
  bool finished_ = false;
  std::filesystem::path link_;  // temporary link made by open_file, removed on destruction
};

}  // namespace reach::eeg
