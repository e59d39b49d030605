#pragma once
// GDF / EDF / BDF (uncompressed) with their events. Other files are refused before libbiosig sees
// them (its format sniffing has crashed on crafted bytes), and so are GDF/EDF/BDF headers that
// announce more than the file holds (records, event table, header tags): libbiosig 2.5 allocates
// what they say before it reads.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

struct BiosigOptions {
  // libbiosig's OVERFLOWDETECTION flag: samples outside a channel's [DigMin, DigMax] become NaN.
  // Off by default, so that the samples are the stored values scaled to physical units (what
  // MNE returns too).
  bool overflow_detection = false;
  // false (default): any NaN or infinite sample (a missing value stored in the file, or an
  // overflow flagged by overflow_detection) is a DataError "data.non_finite" naming the channel
  // and the sample. true: such samples are returned as they are.
  bool allow_non_finite = false;
};

// The most read_biosig loads as samples: the block of doubles libbiosig fills (samples x channels x
// 8 bytes). A file announcing more is refused (DataError "data.bad_shape") before it is allocated;
// the returned Recording holds a copy as large again.
inline constexpr std::uint64_t kMaxBiosigSampleBytes = std::uint64_t{4} << 30;  // 4 GiB

// Samples are returned in physical units as the file's header scales them
// (e.g. µV for the exo GDF). Throws DataError naming the file on any failure.
// Events keep the file's codes (Event::code = biosig TYP), 0-based sample positions
// (biosig POS, rescaled if the event table has its own sampling rate) and durations; they are
// sorted by sample. Events may lie at or past n_samples() (the exo GDF's ExperimentStop does):
// check the range before indexing. Event::label is biosig's description of the code when it has
// one, else the OpenViBE stimulation name (openvibe_stimulation_name), else empty.
Recording read_biosig(const std::filesystem::path& path);
Recording read_biosig(const std::filesystem::path& path, const BiosigOptions& options);

// What a file holds, from its header and event table alone (the samples are not decoded: memory
// stays bounded whatever the file's size). The same checks and errors as read_biosig, but for
// those of the samples themselves (non-finite values).
struct BiosigHeader {
  double srate_hz = 0.0;
  std::vector<std::string> channel_names;
  std::int64_t n_samples = 0;
  std::int64_t n_events = 0;
  std::string format;  // libbiosig's name of the file type, e.g. "GDF"
};
BiosigHeader read_biosig_header(const std::filesystem::path& path);

// OpenViBE stimulation codes found in the exo data set's GDF files.
namespace openvibe {
inline constexpr int kExperimentStart = 32769;         // 0x8001
inline constexpr int kExperimentStop = 32770;          // 0x8002
inline constexpr int kVisualStimulationStart = 32779;  // 0x800B, the audio cue of a trial
inline constexpr int kVisualStimulationStop = 32780;   // 0x800C
inline constexpr int kLabel00 = 33024;                 // 0x8100; Label_0k = kLabel00 + k
}  // namespace openvibe

// Name of an OpenViBE stimulation code ("ExperimentStart", "VisualStimulationStart",
// "Label_00".."Label_1F", ...); empty when the code is not one of them.
std::string openvibe_stimulation_name(int code);

}  // namespace reach::eeg
