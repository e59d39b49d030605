// GDF / EDF / BDF through libbiosig, once biosig_precheck.cpp has checked what it relies on.
#include "reach/eeg/biosig_reader.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

#include "biosig_header.hpp"
#include "biosig_precheck.hpp"
#include "biosig_read.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {

std::string detail::trim(const char* s, std::size_t max_len) {
  std::size_t n = 0;
  while (n < max_len && s[n] != '\0') ++n;
  std::size_t b = 0;
  while (b < n && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r' || s[b] == '\n')) ++b;
  while (n > b && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
    --n;
  return std::string(s + b, n - b);
}

namespace {

using detail::HdrPtr;
using detail::trim;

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

// Formats whose samples follow the header in the same file, so that the file size bounds NRec.
bool data_in_same_file(enum FileFormat t) { return t == GDF || t == GDF1 || t == EDF || t == BDF; }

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

// The size of a regular, non-empty file.
std::uintmax_t checked_file_size(const fs::path& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw DataError("not_found", path.string() + ": file not found");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", path.string() + ": expected a regular file, found something else");
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) throw DataError("not_found", path.string() + ": cannot read the file size: " + ec.message());
  if (file_size == 0)
    throw DataError("truncated", path.string() + ": expected a biosignal file, found an empty file");
  return file_size;
}

// sopen() on a file that passed the pre-checks.
HdrPtr open_header(const fs::path& path) {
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
  return h;
}

// What the opened header announces, once checked.
struct Shape {
  std::vector<std::string> names;  // the channels switched on
  std::uint64_t n_rec = 0, n_samples = 0;
};

// Header sanity: everything sread() will rely on.
Shape check_header(const HDRTYPE* hdr, const std::string& who, std::uintmax_t file_size) {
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

  Shape s;
  for (int k = 0; k < hdr->NS; ++k) {
    const CHANNEL_TYPE& c = hdr->CHANNEL[k];
    if (c.OnOff != 1) continue;
    std::string label = trim(c.Label, sizeof(c.Label));
    if (label.empty()) label = "ch" + std::to_string(k + 1);
    s.names.push_back(std::move(label));
  }
  if (s.names.empty())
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
  if (data_in_same_file(hdr->TYPE)) {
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
  // The block sread() allocates (doubles), checked before it does; read_biosig's copy doubles it.
  constexpr std::uint64_t kMaxValues = kMaxBiosigSampleBytes / sizeof(double);
  if (n_samples > kMaxValues / s.names.size())
    throw DataError("bad_shape", who + ": the header announces " + std::to_string(n_samples) + " samples x " +
                                     std::to_string(s.names.size()) + " channels x 8 bytes, expected at most " +
                                     std::to_string(kMaxBiosigSampleBytes) +
                                     " bytes (4 GiB, kMaxBiosigSampleBytes) of samples");
  s.n_rec = n_rec;
  s.n_samples = n_samples;
  return s;
}

// The samples, calibrated to physical units, one row per channel.
Recording read_samples(HDRTYPE* hdr, const fs::path& path, const std::string& who, const BiosigOptions& options,
                       Shape shape) {
  biosig_reset_flag(hdr, BIOSIG_FLAG_UCAL);
  biosig_reset_flag(hdr, BIOSIG_FLAG_ROW_BASED_CHANNELS);
  if (options.overflow_detection)
    biosig_set_flag(hdr, BIOSIG_FLAG_OVERFLOWDETECTION);
  else
    biosig_reset_flag(hdr, BIOSIG_FLAG_OVERFLOWDETECTION);

  std::size_t got = 0;
  {
    const StdoutToStderr quiet;
    got = sread(nullptr, 0, static_cast<std::size_t>(shape.n_rec), hdr);
  }
  if (biosig_check_error(hdr) != 0) throw biosig_error(hdr, path, "sread");
  if (got != shape.n_rec)
    throw DataError("truncated", who + ": expected " + std::to_string(shape.n_rec) +
                                     " data records, libbiosig read " + std::to_string(got));
  const std::size_t rows = hdr->data.size[0], cols = hdr->data.size[1];
  if (hdr->data.block == nullptr || rows != shape.n_samples || cols != shape.names.size())
    throw DataError("bad_shape", who + ": expected a data block of " + std::to_string(shape.n_samples) +
                                     " samples x " + std::to_string(shape.names.size()) +
                                     " channels, libbiosig returned " + std::to_string(rows) +
                                     " x " + std::to_string(cols));

  Recording rec;
  rec.source = path;
  rec.srate_hz = hdr->SampleRate;
  rec.channel_names = std::move(shape.names);
  const Eigen::Map<const Eigen::MatrixXd> block(hdr->data.block, static_cast<Eigen::Index>(rows),
                                                static_cast<Eigen::Index>(cols));
  rec.data = block.transpose();
  if (!options.allow_non_finite) require_finite(rec);
  return rec;
}

// Both readers: header_out set reads the header alone (every check but the samples' own).
Recording read_checked(const fs::path& path, const BiosigOptions& options, BiosigHeader* header_out) {
  const std::uintmax_t file_size = checked_file_size(path);
  detail::precheck_header(path, file_size);

  HdrPtr h = open_header(path);
  HDRTYPE* hdr = h.get();
  const std::string fmt = GetFileTypeString(hdr->TYPE) != nullptr ? GetFileTypeString(hdr->TYPE) : "?";
  const std::string who = path.string() + " (" + fmt + ")";
  Shape shape = check_header(hdr, who, file_size);

  if (header_out) {
    header_out->srate_hz = hdr->SampleRate;
    header_out->channel_names = shape.names;
    header_out->n_samples = static_cast<std::int64_t>(shape.n_samples);
    header_out->n_events = static_cast<std::int64_t>(hdr->EVENT.N);
    header_out->format = fmt;
    return {};
  }

  Recording rec = read_samples(hdr, path, who, options, std::move(shape));
  detail::copy_events(hdr, who, rec);
  sort_events(rec);
  return rec;  // h's destructor closes the file and frees the header and the data block
}

}  // namespace

Recording read_biosig(const fs::path& path) { return read_biosig(path, BiosigOptions{}); }

Recording read_biosig(const fs::path& path, const BiosigOptions& options) { return read_checked(path, options, nullptr); }

BiosigHeader read_biosig_header(const fs::path& path) {
  BiosigHeader h;
  read_checked(path, BiosigOptions{}, &h);
  return h;
}

}  // namespace reach::eeg
