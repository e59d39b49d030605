// What libbiosig's sopen() relies on in a GDF/EDF/BDF header, checked against the file size
// before it reads the file: the channel headers, the data records, EDF+ annotations and GDF 2
// header 3 (the fixed header and the event table have files of their own).
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "biosig_precheck.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg::detail {
namespace {

// out = a * b + c, false on overflow.
bool mul_add(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t& out) {
  if (b != 0 && a > (std::numeric_limits<std::uint64_t>::max() - c) / b) return false;
  out = a * b + c;
  return true;
}

// Bytes per sample of the GDF data types this reader accepts (GDFTYP): int8..uint64, float32,
// float64. Bit-packed (256+n, 512+n) and float128 types are refused: for those libbiosig's
// bytes-per-record arithmetic, on which the event table position depends, is not checked here.
unsigned gdf_type_bytes(std::uint64_t typ) {
  switch (typ) {
    case 1: case 2: return 1;
    case 3: case 4: return 2;
    case 5: case 6: case 16: return 4;
    case 7: case 8: case 17: return 8;
    default: return 0;
  }
}

// The whole header, read once; `need` <= file size is checked by the caller.
std::vector<unsigned char> read_prefix(const fs::path& path, std::uint64_t need) {
  std::vector<unsigned char> buf(static_cast<std::size_t>(need));
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(need));
  if (static_cast<std::uint64_t>(in.gcount()) != need)
    throw DataError("truncated", path.string() + ": expected to read a " + u64(need) +
                                     "-byte header, read " + u64(static_cast<std::uint64_t>(in.gcount())));
  return buf;
}

// Where each channel's samples lie in a data record (the same offsets in EDF, GDF 1 and 2).
struct RecordLayout {
  std::size_t spr_at = 0;                // offset of the channels' samples-per-record fields
  std::uint64_t bytes_per_record = 0;
  std::vector<std::uint64_t> channel_at;  // byte offset of each channel in a record
};

// Per-channel samples per record and sample sizes.
RecordLayout check_channels(const std::vector<unsigned char>& hdr, const FixedHeader& f) {
  const std::string& who = f.who;
  const std::uint64_t ns = f.ns;
  RecordLayout r;
  r.spr_at = 256 + 216 * ns;
  const std::size_t type_at = 256 + 220 * ns;
  std::uint64_t spr_lcm = 1;
  r.channel_at.resize(ns);
  for (std::uint64_t k = 0; k < ns; ++k) {
    r.channel_at[k] = r.bytes_per_record;
    std::uint64_t spr = 0, bytes = 0;
    if (f.gdf) {
      spr = le_uint(&hdr[r.spr_at + 4 * k], 4);
      const std::uint64_t typ = le_uint(&hdr[type_at + 4 * k], 4);
      bytes = gdf_type_bytes(typ);
      if (bytes == 0)
        throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected a GDF data type 1-8 (integers), "
                                     "16 (float32) or 17 (float64), found " + u64(typ));
    } else {
      long long v = 0;
      if (!ascii_int(&hdr[r.spr_at + 8 * k], 8, v) || v < 0)
        throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected samples per record >= 0 at offset " +
                                     u64(r.spr_at + 8 * k) + ", found '" +
                                     std::string(reinterpret_cast<const char*>(&hdr[r.spr_at + 8 * k]), 8) + "'");
      spr = static_cast<std::uint64_t>(v);
      bytes = f.edf ? 2 : 3;
    }
    if (spr > std::numeric_limits<std::uint32_t>::max())  // libbiosig's SPR is 32-bit
      throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected samples per record <= " +
                                   u64(std::numeric_limits<std::uint32_t>::max()) + ", found " + u64(spr));
    r.bytes_per_record += spr * bytes;  // <= 65535 x 2^32 x 8: no overflow
    if (spr > 0) {
      spr_lcm = std::lcm(spr_lcm, spr);  // both < 2^32 here, so the lcm < 2^64
      if (spr_lcm > std::numeric_limits<std::uint32_t>::max())
        throw DataError("parse", who + ": the channels' samples per record have a least common multiple above " +
                                     u64(std::numeric_limits<std::uint32_t>::max()) +
                                     " (libbiosig's 32-bit samples per record); channel " + u64(k + 1) +
                                     " has " + u64(spr));
    }
  }
  if (r.bytes_per_record == 0)
    throw DataError("parse", who + ": expected a data record of at least one sample, found 0 samples per "
                                   "record in all " + u64(ns) + " channels");
  if (r.bytes_per_record > std::numeric_limits<std::uint32_t>::max())
    throw DataError("parse", who + ": expected a data record of at most 4 GiB, the channels announce " +
                                 u64(r.bytes_per_record) + " bytes per record");
  return r;
}

// The data records must fit the file (NRec -1: libbiosig derives it from the file size). Returns
// the byte after the last record.
std::uint64_t check_data_records(const FixedHeader& f, const RecordLayout& r, std::uintmax_t file_size) {
  std::uint64_t data_end = f.head_len;
  if (f.n_rec >= 0) {
    const auto nr = static_cast<std::uint64_t>(f.n_rec);
    if (!mul_add(nr, r.bytes_per_record, f.head_len, data_end) || data_end > file_size)
      throw DataError("truncated", f.who + ": the header announces " + u64(nr) + " data records (offset 236) of " +
                                       u64(r.bytes_per_record) + " bytes after a " + u64(f.head_len) +
                                       "-byte header (expected a file of at least " +
                                       (data_end > file_size ? u64(data_end) : std::string("2^64")) +
                                       " bytes), found " + u64(file_size) + " bytes");
  }
  return data_end;
}

// EDF+/BDF+ annotation channels: libbiosig strlen()s their bytes, concatenated over the records,
// in a buffer it does not terminate (found by fuzz_biosig: a heap read past it). The standard
// pads every record's annotations with NULs, so the last byte of the last record must be 0.
void check_edf_annotations(const fs::path& path, const std::vector<unsigned char>& hdr, const FixedHeader& f,
                           const RecordLayout& r, std::uintmax_t file_size) {
  const std::string& who = f.who;
  // libbiosig derives the record count from the file size for NRec 0 as for -1 (measured).
  const std::uint64_t records = f.n_rec > 0 ? static_cast<std::uint64_t>(f.n_rec)
                                            : (file_size - f.head_len) / r.bytes_per_record;
  for (std::uint64_t k = 0; k < f.ns; ++k) {
    const char* label = reinterpret_cast<const char*>(&hdr[256 + 16 * k]);
    if (std::memcmp(label, "EDF Annotations", 15) != 0 && std::memcmp(label, "BDF Annotations", 15) != 0) continue;
    long long spr = 0;
    (void)ascii_int(&hdr[r.spr_at + 8 * k], 8, spr);  // checked by check_channels
    if (spr < 1)
      throw DataError("parse", who + ": channel " + u64(k + 1) + " (annotations): expected samples per record >= 1, found " +
                                   std::to_string(spr));
    if (records == 0) continue;
    const std::uint64_t last = f.head_len + (records - 1) * r.bytes_per_record + r.channel_at[k] +
                               static_cast<std::uint64_t>(spr) * (f.edf ? 2 : 3) - 1;
    std::ifstream ain(path, std::ios::binary);
    ain.seekg(static_cast<std::streamoff>(last));
    const int c = ain.get();
    if (c != 0)
      throw DataError("parse", who + ": channel " + u64(k + 1) + " (annotations): expected the last byte of the "
                                   "last record (byte " + u64(last) + ") to be 0 (annotations end with NUL "
                                   "padding), found " + std::to_string(c));
  }
}

// Header 3 tag 1, event descriptions: libbiosig takes a 0-terminated string, then another while
// the next byte is not 0, with no bound (valgrind: it reads past the value otherwise). So the list
// must close with an empty string inside the value. Codes are 0..255, so more descriptions than
// that cannot be meant (a sanity bound, not a seen overflow).
void check_event_descriptions(const std::vector<unsigned char>& hdr, const std::string& who, std::uint64_t pos,
                              std::uint64_t len) {
  std::uint64_t at = pos + 4, n_strings = 0;
  const std::uint64_t end = pos + 4 + len;
  for (;;) {
    while (at < end && hdr[at] != 0) ++at;
    ++n_strings;
    if (at + 1 >= end)
      throw DataError("parse", who + ": header 3 tag 1 (event descriptions) at byte " + u64(pos) +
                                   " does not end its list with an empty string inside its " + u64(len) +
                                   " bytes");
    if (hdr[++at] == 0) break;
  }
  if (n_strings > 256)
    throw DataError("parse", who + ": header 3 tag 1 lists " + u64(n_strings) +
                                 " event descriptions, more than the 256 event codes they can name");
}

// GDF 2 header 3: tag (1 byte, 0 ends the list), value length (3 bytes), value. Tags must stay
// inside the header, end with the 0 tag and fit libbiosig's fixed buffers.
void check_gdf_header3(const std::vector<unsigned char>& hdr, const FixedHeader& f) {
  const std::string& who = f.who;
  const std::uint64_t head_len = f.head_len;
  std::uint64_t pos = 256 * (f.ns + 1);
  while (true) {
    if (pos >= head_len)
      throw DataError("parse", who + ": header 3 (byte " + u64(256 * (f.ns + 1)) + " on) has no terminating 0 tag "
                                   "before the end of the " + u64(head_len) + "-byte header");
    const unsigned tag = hdr[pos];
    if (tag == 0) break;
    if (pos + 4 > head_len)
      throw DataError("parse", who + ": header 3 tag " + std::to_string(tag) + " at byte " + u64(pos) +
                                   " is cut by the end of the header");
    const std::uint64_t len = le_uint(&hdr[pos + 1], 3);
    if (pos + 4 + len > head_len)
      throw DataError("parse", who + ": header 3 tag " + std::to_string(tag) + " at byte " + u64(pos) +
                                   " announces " + u64(len) + " bytes, the header has " +
                                   u64(head_len - pos - 4) + " left");
    const std::uint64_t max_len = tag == 3 ? 128 : tag == 5 ? 16 : len;
    if (len > max_len)
      throw DataError("parse", who + ": header 3 tag " + std::to_string(tag) +
                                   (tag == 3 ? " (manufacturer)" : " (IP address)") + " announces " + u64(len) +
                                   " bytes, expected at most " + u64(max_len));
    if (tag == 1) check_event_descriptions(hdr, who, pos, len);
    pos += 4 + len;
  }
}

}  // namespace

// libbiosig 2.5 trusts the headers of GDF/EDF/BDF files. Measured on crafted files:
// - a 0 header length or a NUL inside an EDF number makes sopen() read outside its buffers;
// - sopen() reads the GDF event table (when more than 8 bytes follow the data records, at
//   HeadLen + NRec x bytes-per-record) and reallocs 8 + N x (6, 12, 14 or 20 by mode) bytes,
//   computed in 32 bits, for the N the table announces, before finding that the file is short:
//   fuzz_biosig's OOM input (GDF 1.25, NS 1, SPR 0, so the table sits right after the header)
//   announced N = 3224474624 and got a 2.0 GiB realloc;
// - channel SPRs whose least common multiple does not fit libbiosig's 32-bit SPR;
// - GDF 2 header-3 tags that run past the header, lack the terminating 0 tag, or overflow
//   libbiosig's fixed buffers (tag 3 manufacturer > 128 bytes, tag 5 IP address > 16 bytes),
//   and tag-1 event description lists libbiosig would read past (see the check);
// - (fuzz_biosig) the Alpha-Trace magic inside the first 4 KiB, EDF+ subfields libbiosig
//   strtok()s without checking, EDF+ annotations without a final NUL.
// So everything sopen() relies on is checked here first, against the file size.
void precheck_header(const fs::path& path, std::uintmax_t file_size) {
  const FixedHeader f = precheck_fixed_header(path, file_size);
  const bool gdf2 = f.gdf && f.version >= 200;
  // GDF 2 header 3 (tags) lies between the channel headers and HeadLen (<= 16 MiB); otherwise only
  // the channel headers are needed.
  const std::vector<unsigned char> hdr = read_prefix(path, gdf2 ? f.head_len : 256 * (f.ns + 1));
  const RecordLayout r = check_channels(hdr, f);
  const std::uint64_t data_end = check_data_records(f, r, file_size);
  if (f.edf || f.bdf) check_edf_annotations(path, hdr, f, r, file_size);
  // A GDF 2 without header 3 has nothing more to check there.
  if (gdf2 && f.head_len > 256 * (f.ns + 1)) check_gdf_header3(hdr, f);
  precheck_gdf_event_table(path, file_size, f, data_end);
}

}  // namespace reach::eeg::detail
