#include "reach/eeg/biosig_reader.hpp"

#include <algorithm>

#include <biosig.h>
#include <unistd.h>
// biosig-dev.h defines isfinite() as a macro when <math.h> has not: it would break std::isfinite.
#ifdef isfinite
#undef isfinite
#endif

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

// Owns a libbiosig header. destructHDR() closes the file (sclose) and frees every buffer,
// including the data block sread() allocates, so one deleter covers every path.
struct HdrDeleter {
  void operator()(HDRTYPE* h) const noexcept {
    if (h != nullptr) destructHDR(h);
  }
};
using HdrPtr = std::unique_ptr<HDRTYPE, HdrDeleter>;

// After a failed sopen() libbiosig 2.5 may leave NS larger than the CHANNEL array it allocated
// (e.g. a GDF header whose NS field is corrupt); sclose(), called by destructHDR(), walks
// CHANNEL[0..NS) and would read out of bounds. Nothing else there uses NS.
void release_failed(HdrPtr& h) {
  if (h) h->NS = 0;
  h.reset();
}

const char* error_name(int num) {
  switch (num) {
    case B4C_FORMAT_UNKNOWN: return "unknown format";
    case B4C_FORMAT_UNSUPPORTED: return "unsupported format";
    case B4C_CANNOT_OPEN_FILE: return "cannot open file";
    case B4C_INSUFFICIENT_MEMORY:
    case B4C_MEMORY_ALLOCATION_FAILED: return "out of memory";
    case B4C_ENDIAN_PROBLEM: return "endian problem";
    case B4C_CRC_ERROR: return "CRC error";
    case B4C_DATATYPE_UNSUPPORTED: return "unsupported data type";
    case B4C_DECOMPRESSION_FAILED: return "decompression failed";
    case B4C_INCOMPLETE_FILE: return "incomplete file";
    case B4C_CHAR_ENCODING_UNSUPPORTED: return "unsupported character encoding";
    default: return "error";
  }
}

std::string trim(const char* s, std::size_t max_len) {
  std::size_t n = 0;
  while (n < max_len && s[n] != '\0') ++n;
  std::size_t b = 0;
  while (b < n && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r' || s[b] == '\n')) ++b;
  while (n > b && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
    --n;
  return std::string(s + b, n - b);
}

DataError biosig_error(HDRTYPE* h, const fs::path& path, const std::string& stage) {
  const int num = h != nullptr ? static_cast<int>(h->AS.B4C_ERRNUM) : -1;
  const char* msg = h != nullptr ? h->AS.B4C_ERRMSG : nullptr;
  const std::string text = msg != nullptr ? trim(msg, std::strlen(msg)) : std::string();
  const std::string detail = "libbiosig " + stage + " failed: " + error_name(num) + " (" +
                             std::to_string(num) + ")" + (text.empty() ? "" : ": " + text);
  if (num == B4C_INCOMPLETE_FILE)
    return DataError("truncated", path.string() + ": expected a complete file, " + detail);
  return DataError("parse", path.string() +
                                ": expected a biosignal file libbiosig can read (GDF, EDF, BDF, "
                                "...), " + detail);
}

// Formats whose samples follow the header in the same file, so that (uncompressed) the file size
// bounds NRec.
bool data_in_same_file(enum FileFormat t) { return t == GDF || t == GDF1 || t == EDF || t == BDF; }

std::int64_t rescale(std::uint32_t v, double from_hz, double to_hz) {
  if (!(from_hz > 0.0) || !(to_hz > 0.0) || from_hz == to_hz) return static_cast<std::int64_t>(v);
  return static_cast<std::int64_t>(std::llround(static_cast<double>(v) * to_hz / from_hz));
}

// Strict integer in a fixed-width, space-padded ASCII field (EDF/BDF headers).
bool ascii_int(const unsigned char* p, std::size_t n, long long& out) {
  std::size_t b = 0, e = n;
  while (b < e && p[b] == ' ') ++b;
  while (e > b && p[e - 1] == ' ') --e;
  if (b == e) return false;
  bool neg = false;
  if (p[b] == '+' || p[b] == '-') {
    neg = p[b] == '-';
    if (++b == e) return false;
  }
  long long v = 0;
  for (std::size_t k = b; k < e; ++k) {
    if (p[k] < '0' || p[k] > '9' || v > 100000000000LL) return false;
    v = v * 10 + (p[k] - '0');
  }
  out = neg ? -v : v;
  return true;
}

std::uint64_t le_uint(const unsigned char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t k = n; k-- > 0;) v = (v << 8) | p[k];
  return v;
}

// libbiosig 2.5 trusts the header-length and channel-count fields of GDF/EDF/BDF files: a
// corrupt one (a 0 header length, a NUL inside an EDF number) makes sopen() read outside its
// buffers. Check them first; other formats go to libbiosig unchecked.
void precheck_header(const fs::path& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[256] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = static_cast<std::size_t>(in.gcount());
  const bool edf = got >= 8 && std::memcmp(h, "0       ", 8) == 0;
  const bool bdf = got >= 8 && std::memcmp(h, "\xff" "BIOSEMI", 8) == 0;
  const bool gdf = got >= 5 && std::memcmp(h, "GDF ", 4) == 0 && (h[4] == '1' || h[4] == '2' || h[4] == '3');
  // Only the formats the readers promise reach libbiosig: its sniffing of anything else has
  // crashed on 2 KiB of crafted bytes (a NULL FILE* fread in sopen), found by fuzz_biosig.
  if (!edf && !bdf && !gdf) {
    std::string magic;
    for (std::size_t k = 0; k < std::min<std::size_t>(got, 8); ++k)
      magic += (h[k] >= 32 && h[k] < 127) ? static_cast<char>(h[k]) : '.';
    throw DataError("parse", path.string() + ": not a GDF, EDF or BDF file (it starts with '" + magic +
                                 "'; GDF starts with 'GDF 1.', 'GDF 2.' or 'GDF 3.', EDF with '0' and 7 spaces, BDF with 0xFF 'BIOSEMI')");
  }
  const std::string fmt = edf ? "EDF" : bdf ? "BDF" : "GDF";
  const std::string who = path.string() + " (" + fmt + ")";
  if (got < sizeof h)
    throw DataError("truncated", who + ": expected a 256-byte fixed header, found a " +
                                     std::to_string(got) + "-byte file");
  std::uint64_t ns = 0, head_len = 0;
  if (edf || bdf) {
    for (std::size_t k = 8; k < sizeof h; ++k)
      if (h[k] < 32)
        throw DataError("parse", who + ": expected printable ASCII in the fixed header, found byte " +
                                     std::to_string(h[k]) + " at offset " + std::to_string(k));
    long long v_ns = 0, v_len = 0, v_nrec = 0;
    if (!ascii_int(h + 252, 4, v_ns) || v_ns < 1)
      throw DataError("parse", who + ": expected a channel count >= 1 at offset 252, found '" +
                                   std::string(reinterpret_cast<const char*>(h + 252), 4) + "'");
    if (!ascii_int(h + 184, 8, v_len))
      throw DataError("parse", who + ": expected the header length at offset 184, found '" +
                                   std::string(reinterpret_cast<const char*>(h + 184), 8) + "'");
    if (!ascii_int(h + 236, 8, v_nrec) || v_nrec < -1)
      throw DataError("parse", who + ": expected the number of records at offset 236, found '" +
                                   std::string(reinterpret_cast<const char*>(h + 236), 8) + "'");
    ns = static_cast<std::uint64_t>(v_ns);
    head_len = v_len < 0 ? 0 : static_cast<std::uint64_t>(v_len);
    if (head_len != 256 * (ns + 1))
      throw DataError("parse", who + ": expected a header length of 256 x (1 + " +
                                   std::to_string(ns) + " channels) = " +
                                   std::to_string(256 * (ns + 1)) + " bytes, found " +
                                   std::to_string(v_len));
  } else if (h[4] == '1') {  // GDF 1.x: header length in bytes (int64), NS uint32
    head_len = le_uint(h + 184, 8);
    ns = le_uint(h + 252, 4);
  } else {  // GDF 2.x/3.x: header length in 256-byte blocks (uint16), NS uint16
    head_len = 256 * le_uint(h + 184, 2);
    ns = le_uint(h + 252, 2);
  }
  if (ns < 1 || ns > 65535)
    throw DataError("parse", who + ": expected 1..65535 channels, found " + std::to_string(ns));
  if (head_len < 256 * (ns + 1))
    throw DataError("parse", who + ": expected a header of at least 256 x (1 + " +
                                 std::to_string(ns) + " channels) bytes, found a header length of " +
                                 std::to_string(head_len));
  if (head_len > file_size)
    throw DataError("truncated", who + ": the header announces " + std::to_string(head_len) +
                                     " bytes, found a " + std::to_string(file_size) + "-byte file");
}

// libbiosig prints some warnings on stdout (e.g. "Warning GDF v1: SampleRate in Eventtable is not
// set" for every exo GDF), which would corrupt a program's machine-readable stdout (JSON output).
// While a libbiosig call runs, file descriptor 1 is pointed at stderr; the mutex keeps concurrent
// readers from interleaving the swaps. If the descriptors cannot be duplicated nothing changes.
class StdoutToStderr {
public:
  StdoutToStderr() : lock_(mutex()) {
    std::fflush(stdout);
    saved_ = ::dup(STDOUT_FILENO);
    if (saved_ >= 0 && ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
      ::close(saved_);
      saved_ = -1;
    }
  }
  ~StdoutToStderr() {
    if (saved_ < 0) return;
    std::fflush(stdout);
    (void)::dup2(saved_, STDOUT_FILENO);
    ::close(saved_);
  }
  StdoutToStderr(const StdoutToStderr&) = delete;
  StdoutToStderr& operator=(const StdoutToStderr&) = delete;

private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
};

}  // namespace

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

Recording read_biosig(const fs::path& path) { return read_biosig(path, BiosigOptions{}); }

Recording read_biosig(const fs::path& path, const BiosigOptions& options) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw DataError("not_found", path.string() + ": file not found");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", path.string() + ": expected a regular file, found something else");
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) throw DataError("not_found", path.string() + ": cannot read the file size: " + ec.message());
  if (file_size == 0)
    throw DataError("truncated", path.string() + ": expected a biosignal file, found an empty file");

  // A gzip-compressed file (libbiosig may read some transparently) is not bounded by its size.
  // (hdr->FILE.COMPRESSION cannot tell: constructHDR leaves it uninitialised.)
  bool gzipped = false;
  {
    std::ifstream in(path, std::ios::binary);
    unsigned char magic[2] = {0, 0};
    in.read(reinterpret_cast<char*>(magic), 2);
    gzipped = in.gcount() == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  }

  if (!gzipped) precheck_header(path, file_size);

  HdrPtr h(constructHDR(0, 0));
  if (!h) throw DataError("parse", path.string() + ": libbiosig could not allocate a header");
  HDRTYPE* opened = nullptr;
  {
    const StdoutToStderr quiet;
    opened = sopen(path.c_str(), "r", h.get());
  }
  if (opened == nullptr) {
    // Not seen with libbiosig 2.5 (sopen returns the header it was given); if it ever happens the
    // header's ownership is unknown, so leak it rather than risk a double free.
    (void)h.release();
    throw DataError("parse", path.string() + ": libbiosig sopen returned no header");
  }
  if (opened != h.get()) {  // defensive: take ownership of what sopen returned
    (void)h.release();
    h.reset(opened);
  }
  if (biosig_check_error(h.get()) != 0) {
    DataError err = biosig_error(h.get(), path, "sopen");
    release_failed(h);
    throw err;
  }

  HDRTYPE* hdr = h.get();
  const std::string fmt = GetFileTypeString(hdr->TYPE) != nullptr ? GetFileTypeString(hdr->TYPE) : "?";
  const std::string who = path.string() + " (" + fmt + ")";

  // --- header sanity: everything sread() will rely on ---
  if (hdr->NS == 0 || hdr->CHANNEL == nullptr)
    throw DataError("bad_shape", who + ": expected at least one channel, found none");
  if (hdr->NRec < 0)
    throw DataError("parse", who + ": expected a known number of data records, found NRec = " +
                                 std::to_string(hdr->NRec));
  if (hdr->SPR == 0)
    throw DataError("bad_shape", who + ": expected samples per record > 0, found 0");
  if (!(std::isfinite(hdr->SampleRate) && hdr->SampleRate > 0.0))
    throw DataError("parse", who + ": expected a positive sampling rate, found " +
                                 std::to_string(hdr->SampleRate));

  std::vector<std::string> names;
  for (int k = 0; k < hdr->NS; ++k) {
    const CHANNEL_TYPE& c = hdr->CHANNEL[k];
    if (c.OnOff != 1) continue;
    std::string label = trim(c.Label, sizeof(c.Label));
    if (label.empty()) label = "ch" + std::to_string(k + 1);
    names.push_back(std::move(label));
  }
  if (names.empty())
    throw DataError("bad_shape", who + ": expected at least one data channel, found none switched on");

  const auto n_rec = static_cast<std::uint64_t>(hdr->NRec);
  const std::uint64_t spr = hdr->SPR;
  if (n_rec > std::numeric_limits<std::uint64_t>::max() / spr)
    throw DataError("bad_shape", who + ": NRec x SPR overflows");
  const std::uint64_t n_samples = n_rec * spr;
  if (n_samples == 0)
    throw DataError("bad_shape", who + ": expected at least one sample, found 0 data records");
  // Bound what sread() will allocate: for formats with their samples in this file, the header
  // must fit the file (libbiosig would otherwise try to allocate what a corrupt NRec says).
  if (data_in_same_file(hdr->TYPE) && !gzipped) {
    const std::uint64_t bpb = hdr->AS.bpb;
    if (bpb == 0) throw DataError("parse", who + ": expected bytes per record > 0, found 0");
    const bool overflow = n_rec > (std::numeric_limits<std::uint64_t>::max() - hdr->HeadLen) / bpb;
    const std::string need = overflow ? "more than 2^64" : std::to_string(hdr->HeadLen + n_rec * bpb);
    if (overflow || hdr->HeadLen + n_rec * bpb > file_size)
      throw DataError("truncated", who + ": file is truncated: the header announces " +
                                       std::to_string(n_rec) + " records of " + std::to_string(bpb) +
                                       " bytes after a " + std::to_string(hdr->HeadLen) +
                                       "-byte header (expected at least " + need +
                                       " bytes), found " + std::to_string(file_size) + " bytes");
  }
  constexpr std::uint64_t kMaxValues = std::uint64_t{1} << 31;  // 16 GiB of doubles
  if (n_samples > kMaxValues / names.size())
    throw DataError("bad_shape", who + ": " + std::to_string(n_samples) + " samples x " +
                                     std::to_string(names.size()) + " channels is too large to load");

  // --- read: calibrated to physical units, one column per channel ---
  biosig_reset_flag(hdr, BIOSIG_FLAG_UCAL);
  biosig_reset_flag(hdr, BIOSIG_FLAG_ROW_BASED_CHANNELS);
  if (options.overflow_detection)
    biosig_set_flag(hdr, BIOSIG_FLAG_OVERFLOWDETECTION);
  else
    biosig_reset_flag(hdr, BIOSIG_FLAG_OVERFLOWDETECTION);

  std::size_t got = 0;
  {
    const StdoutToStderr quiet;
    got = sread(nullptr, 0, static_cast<std::size_t>(n_rec), hdr);
  }
  if (biosig_check_error(hdr) != 0) throw biosig_error(hdr, path, "sread");
  if (got != n_rec)
    throw DataError("truncated", who + ": expected " + std::to_string(n_rec) +
                                     " data records, libbiosig read " + std::to_string(got));
  const std::size_t rows = hdr->data.size[0], cols = hdr->data.size[1];
  if (hdr->data.block == nullptr || rows != n_samples || cols != names.size())
    throw DataError("bad_shape", who + ": expected a data block of " + std::to_string(n_samples) +
                                     " samples x " + std::to_string(names.size()) +
                                     " channels, libbiosig returned " + std::to_string(rows) +
                                     " x " + std::to_string(cols));

  Recording rec;
  rec.source = path;
  rec.srate_hz = hdr->SampleRate;
  rec.channel_names = std::move(names);
  const Eigen::Map<const Eigen::MatrixXd> block(hdr->data.block, static_cast<Eigen::Index>(rows),
                                                static_cast<Eigen::Index>(cols));
  rec.data = block.transpose();
  if (!options.allow_non_finite) require_finite(rec);

  // --- events ---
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
  sort_events(rec);
  return rec;  // h's destructor closes the file and frees the header and the data block
}

}  // namespace reach::eeg
