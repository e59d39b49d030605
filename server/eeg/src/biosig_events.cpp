// Events of GDF/EDF/BDF files: the GDF event table checked before libbiosig allocates it, and the
// events libbiosig read, with their names.
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

#include "biosig_precheck.hpp"
#include "biosig_read.hpp"
#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace detail {
namespace {

// Largest event count accepted in a GDF event table: the GDF 2 field's maximum (24 bits). It also
// keeps libbiosig's table size (8 + N x 20 bytes), which it computes in 32 bits, from wrapping.
constexpr std::uint64_t kMaxGdfEvents = (std::uint64_t{1} << 24) - 1;

std::int64_t rescale(std::uint32_t v, double from_hz, double to_hz) {
  if (!(from_hz > 0.0) || !(to_hz > 0.0) || from_hz == to_hz) return static_cast<std::int64_t>(v);
  return static_cast<std::int64_t>(std::llround(static_cast<double>(v) * to_hz / from_hz));
}

}  // namespace

// libbiosig reads the table when more than 8 bytes follow the data records (not when NRec is -1)
// and allocates what its count says before reading it.
void precheck_gdf_event_table(const fs::path& path, std::uintmax_t file_size, const FixedHeader& f,
                              std::uint64_t data_end) {
  if (!(f.gdf && f.n_rec >= 0 && file_size - data_end > 8)) return;
  const std::string& who = f.who;
  unsigned char ev[8] = {};
  std::ifstream evin(path, std::ios::binary);
  evin.seekg(static_cast<std::streamoff>(data_end));
  evin.read(reinterpret_cast<char*>(ev), sizeof ev);
  if (evin.gcount() != 8)
    throw DataError("truncated", who + ": cannot read the event table header at byte " + u64(data_end));
  const unsigned mode = ev[0];
  // N: uint32 at bytes 4-7 before version 1.94 (bytes 1-3 the table's sampling rate), 24-bit at
  // bytes 1-3 from 1.94 on (bytes 4-7 a float32 sampling rate) -- libbiosig's switch.
  const std::uint64_t n = f.version < 194 ? le_uint(ev + 4, 4) : le_uint(ev + 1, 3);
  if (mode != 1 && mode != 3 && mode != 5 && mode != 7)
    throw DataError("parse", who + ": expected event table mode 1, 3, 5 or 7 at byte " + u64(data_end) +
                                 ", found " + std::to_string(mode));
  if (n > kMaxGdfEvents)
    throw DataError("parse", who + ": the event table at byte " + u64(data_end) + " announces " + u64(n) +
                                 " events, expected at most " + u64(kMaxGdfEvents));
  // POS uint32 + TYP uint16, + CHN uint16 + DUR uint32 (mode bit 2), + time stamp 8 bytes (bit 4).
  const std::uint64_t per_event = 6 + ((mode & 2) != 0 ? 6 : 0) + ((mode & 4) != 0 ? 8 : 0);
  const std::uint64_t need = 8 + n * per_event;
  if (need > file_size - data_end)
    throw DataError("truncated", who + ": the event table at byte " + u64(data_end) + " announces " + u64(n) +
                                     " events of " + u64(per_event) + " bytes (mode " + std::to_string(mode) +
                                     "), expected " + u64(need) + " bytes after the data records, found " +
                                     u64(file_size - data_end));
}

void copy_events(HDRTYPE* hdr, const std::string& who, Recording& rec) {
  const std::size_t n_events = hdr->EVENT.N;
  if (n_events > 0 && (hdr->EVENT.TYP == nullptr || hdr->EVENT.POS == nullptr))
    throw DataError("parse", who + ": the event table announces " + std::to_string(n_events) +
                                 " events but has no TYP/POS arrays");
  const double ev_rate = hdr->EVENT.SampleRate;
  rec.events.reserve(n_events);
  for (std::size_t k = 0; k < n_events; ++k) {
    Event e;
    e.code = hdr->EVENT.TYP[k];
    e.sample = rescale(hdr->EVENT.POS[k], ev_rate, hdr->SampleRate);
    e.duration_samples =
        hdr->EVENT.DUR != nullptr ? rescale(hdr->EVENT.DUR[k], ev_rate, hdr->SampleRate) : 0;
    const char* desc = nullptr;
    if (hdr->EVENT.TYP[k] < hdr->EVENT.LenCodeDesc && hdr->EVENT.CodeDesc != nullptr)
      desc = hdr->EVENT.CodeDesc[hdr->EVENT.TYP[k]];  // user-defined / free-text events
    if (desc != nullptr && *desc != '\0') {
      e.label = trim(desc, std::strlen(desc));
    } else {
      e.label = openvibe_stimulation_name(e.code);
      if (e.label.empty() && hdr->EVENT.TYP[k] >= 256) {
        desc = GetEventDescription(hdr, k);
        if (desc != nullptr) e.label = trim(desc, std::strlen(desc));
      }
    }
    rec.events.push_back(std::move(e));
  }
}

}  // namespace detail

std::string openvibe_stimulation_name(int code) {
  switch (code) {
    case 0x8001: return "ExperimentStart";
    case 0x8002: return "ExperimentStop";
    case 0x8003: return "SegmentStart";
    case 0x8004: return "SegmentStop";
    case 0x8005: return "TrialStart";
    case 0x8006: return "TrialStop";
    case 0x8007: return "BaselineStart";
    case 0x8008: return "BaselineStop";
    case 0x8009: return "RestStart";
    case 0x800A: return "RestStop";
    case 0x800B: return "VisualStimulationStart";
    case 0x800C: return "VisualStimulationStop";
    default: break;
  }
  if (code >= openvibe::kLabel00 && code <= openvibe::kLabel00 + 0x1F) {
    static const char* hex = "0123456789ABCDEF";
    const int k = code - openvibe::kLabel00;
    return std::string("Label_") + hex[k / 16] + hex[k % 16];
  }
  return {};
}

}  // namespace reach::eeg
