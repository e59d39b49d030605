#include "reach/eeg/biosig_reader.hpp"

#include <algorithm>

#include <unistd.h>

#include "biosig_header.hpp"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <string>
#include <system_error>
#include <vector>

#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

using detail::HdrPtr;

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

// Formats whose samples follow the header in the same file, so that the file size bounds NRec.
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

std::string u64(std::uint64_t v) { return std::to_string(v); }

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

// Largest event count accepted in a GDF event table: the GDF 2 field's maximum (24 bits). It also
// keeps libbiosig's table size (8 + N x 20 bytes), which it computes in 32 bits, from wrapping.
constexpr std::uint64_t kMaxGdfEvents = (std::uint64_t{1} << 24) - 1;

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
// - (fuzz_biosig, after the above) the Alpha-Trace magic inside the first 4 KiB, EDF+ subfields
//   libbiosig strtok()s without checking, EDF+ annotations without a final NUL.
// So everything sopen() relies on is checked here first, against the file size.
void precheck_header(const fs::path& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[256] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = static_cast<std::size_t>(in.gcount());
  in.close();
  const bool edf = got >= 8 && std::memcmp(h, "0       ", 8) == 0;
  const bool bdf = got >= 8 && std::memcmp(h, "\xff" "BIOSEMI", 8) == 0;
  const bool gdf = got >= 5 && std::memcmp(h, "GDF ", 4) == 0 && (h[4] == '1' || h[4] == '2' || h[4] == '3');
  if (got >= 2 && h[0] == 0x1f && h[1] == 0x8b)
    throw DataError("parse", path.string() + ": gzip-compressed file: decompress it first (the header "
                                             "must be checked before libbiosig reads it, and libbiosig 2.5 "
                                             "as packaged reads no gzip files anyway)");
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
  {
    // libbiosig's format sniffing searches its first ~4 KiB read (up to a NUL) for the Alpha-Trace
    // magic before it looks at the GDF/EDF/BDF one, then freads a sibling file it could not open
    // (a NULL FILE*): found by fuzz_biosig at offsets 96-1104 of EDF and GDF headers.
    static constexpr char kAlpha[] = "ALPHA-TRACE-MEDICAL";
    std::vector<char> head(8192);
    std::ifstream hin(path, std::ios::binary);
    hin.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(hin.gcount()));
    const auto it = std::search(head.begin(), head.end(), kAlpha, kAlpha + sizeof kAlpha - 1);
    if (it != head.end())
      throw DataError("parse", who + ": expected no Alpha-Trace magic '" + kAlpha + "' in the first " +
                                   u64(head.size()) + " bytes, found it at byte " +
                                   u64(static_cast<std::uint64_t>(it - head.begin())) +
                                   " (libbiosig would read the file as Alpha-Trace)");
  }
  if (got < sizeof h)
    throw DataError("truncated", who + ": expected a 256-byte fixed header, found a " +
                                     std::to_string(got) + "-byte file");
  std::uint64_t ns = 0, head_len = 0;
  long long n_rec = 0;
  int version = 0;  // GDF version x 100
  if (edf || bdf) {
    for (std::size_t k = 8; k < sizeof h; ++k)
      if (h[k] < 32)
        throw DataError("parse", who + ": expected printable ASCII in the fixed header, found byte " +
                                     std::to_string(h[k]) + " at offset " + std::to_string(k));
    long long v_ns = 0, v_len = 0;
    if (!ascii_int(h + 252, 4, v_ns) || v_ns < 1)
      throw DataError("parse", who + ": expected a channel count >= 1 at offset 252, found '" +
                                   std::string(reinterpret_cast<const char*>(h + 252), 4) + "'");
    if (!ascii_int(h + 184, 8, v_len))
      throw DataError("parse", who + ": expected the header length at offset 184, found '" +
                                   std::string(reinterpret_cast<const char*>(h + 184), 8) + "'");
    if (!ascii_int(h + 236, 8, n_rec) || n_rec < -1)
      throw DataError("parse", who + ": expected the number of records at offset 236 (-1 or more), found '" +
                                   std::string(reinterpret_cast<const char*>(h + 236), 8) + "'");
    // EDF+ / BDF+ subfields libbiosig parses with strtok() and then strlen()s unchecked (NULL when
    // missing; found by fuzz_biosig): a patient field of exactly 2 subfields, and a recording
    // field whose 'Startdate' subfield is not followed by a date 'dd-MMM-yyyy' or 'X'.
    if (std::memcmp(h + 192, "EDF+", 4) == 0 || std::memcmp(h + 192, "BDF+", 4) == 0) {
      const auto tokens = [](const unsigned char* p, std::size_t n) {
        std::vector<std::string> out;
        std::string cur;
        for (std::size_t k = 0; k <= n; ++k) {
          if (k == n || p[k] == ' ') {
            if (!cur.empty()) out.push_back(cur);
            cur.clear();
          } else {
            cur += static_cast<char>(p[k]);
          }
        }
        return out;
      };
      const auto patient = tokens(h + 8, 80);
      if (patient.size() == 2)
        throw DataError("parse", who + ": expected the " + fmt.substr(0, 3) + "+ patient field (offset 8) to hold "
                                     "'code sex birthdate name', found 2 subfields: '" + patient[0] + " " +
                                     patient[1] + "'");
      const auto recording = tokens(h + 88, 80);
      if (!recording.empty() && recording[0] == "Startdate") {
        const std::string d = recording.size() > 1 ? recording[1] : std::string();
        const auto dig = [&](std::size_t k) { return d[k] >= '0' && d[k] <= '9'; };
        const auto alpha = [&](std::size_t k) { return std::isalpha(static_cast<unsigned char>(d[k])) != 0; };
        const bool date = d.size() == 11 && dig(0) && dig(1) && d[2] == '-' && alpha(3) && alpha(4) && alpha(5) &&
                          d[6] == '-' && dig(7) && dig(8) && dig(9) && dig(10);
        if (!date && d != "X")
          throw DataError("parse", who + ": expected the " + fmt.substr(0, 3) + "+ recording field (offset 88) to "
                                       "give 'Startdate dd-MMM-yyyy' (or 'Startdate X'), found 'Startdate" +
                                       (d.empty() ? std::string() : " " + d) + "'");
      }
    }
    ns = static_cast<std::uint64_t>(v_ns);
    head_len = v_len < 0 ? 0 : static_cast<std::uint64_t>(v_len);
    if (head_len != 256 * (ns + 1))
      throw DataError("parse", who + ": expected a header length of 256 x (1 + " +
                                   std::to_string(ns) + " channels) = " +
                                   std::to_string(256 * (ns + 1)) + " bytes, found " +
                                   std::to_string(v_len));
  } else {
    const auto digit = [](unsigned char c) { return c >= '0' && c <= '9'; };
    if (h[5] != '.' || !digit(h[6]) || !digit(h[7]))
      throw DataError("parse", who + ": expected the version as 'GDF d.dd' at offset 0, found '" +
                                   std::string(reinterpret_cast<const char*>(h), 8) + "'");
    version = (h[4] - '0') * 100 + (h[6] - '0') * 10 + (h[7] - '0');
    // libbiosig reads 1.90 with the GDF 1 layout but 1.93 with the GDF 2 one, and switches the
    // event table layout at 1.94: those drafts are ambiguous.
    if (version >= 190 && version < 200)
      throw DataError("parse", who + ": expected GDF version 1.00-1.89 or 2.00-3.99, found the draft version " +
                                   std::string(reinterpret_cast<const char*>(h + 4), 4));
    n_rec = static_cast<long long>(le_uint(h + 236, 8));
    if (n_rec < -1)
      throw DataError("parse", who + ": expected the number of data records (offset 236) to be -1 or more, found " +
                                   std::to_string(n_rec));
    if (version < 190) {  // GDF 1.x: header length in bytes (int64), NS uint32
      head_len = le_uint(h + 184, 8);
      ns = le_uint(h + 252, 4);
      const std::uint64_t dur_num = le_uint(h + 244, 4), dur_den = le_uint(h + 248, 4);
      if (dur_num == 0 || dur_den == 0)
        throw DataError("parse", who + ": expected the duration of a data record (offset 244, seconds as "
                                     "numerator/denominator) with both > 0, found " +
                                     u64(dur_num) + "/" + u64(dur_den));
    } else {  // GDF 2.x/3.x: header length in 256-byte blocks (uint16), NS uint16
      head_len = 256 * le_uint(h + 184, 2);
      ns = le_uint(h + 252, 2);
    }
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

  // --- per-channel samples per record and sample sizes (the same offsets in EDF, GDF 1 and 2) ---
  const bool gdf2 = gdf && version >= 200;
  // GDF 2 header 3 (tags) lies between the channel headers and HeadLen (<= 16 MiB); otherwise only
  // the channel headers are needed.
  const std::vector<unsigned char> hdr = read_prefix(path, gdf2 ? head_len : 256 * (ns + 1));
  const std::size_t spr_at = 256 + 216 * ns, type_at = 256 + 220 * ns;
  std::uint64_t bytes_per_record = 0, spr_lcm = 1;
  std::vector<std::uint64_t> channel_at(ns);  // byte offset of each channel in a record
  for (std::uint64_t k = 0; k < ns; ++k) {
    channel_at[k] = bytes_per_record;
    std::uint64_t spr = 0, bytes = 0;
    if (gdf) {
      spr = le_uint(&hdr[spr_at + 4 * k], 4);
      const std::uint64_t typ = le_uint(&hdr[type_at + 4 * k], 4);
      bytes = gdf_type_bytes(typ);
      if (bytes == 0)
        throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected a GDF data type 1-8 (integers), "
                                     "16 (float32) or 17 (float64), found " + u64(typ));
    } else {
      long long v = 0;
      if (!ascii_int(&hdr[spr_at + 8 * k], 8, v) || v < 0)
        throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected samples per record >= 0 at offset " +
                                     u64(spr_at + 8 * k) + ", found '" +
                                     std::string(reinterpret_cast<const char*>(&hdr[spr_at + 8 * k]), 8) + "'");
      spr = static_cast<std::uint64_t>(v);
      bytes = edf ? 2 : 3;
    }
    if (spr > std::numeric_limits<std::uint32_t>::max())  // libbiosig's SPR is 32-bit
      throw DataError("parse", who + ": channel " + u64(k + 1) + ": expected samples per record <= " +
                                   u64(std::numeric_limits<std::uint32_t>::max()) + ", found " + u64(spr));
    bytes_per_record += spr * bytes;  // <= 65535 x 2^32 x 8: no overflow
    if (spr > 0) {
      spr_lcm = std::lcm(spr_lcm, spr);  // both < 2^32 here, so the lcm < 2^64
      if (spr_lcm > std::numeric_limits<std::uint32_t>::max())
        throw DataError("parse", who + ": the channels' samples per record have a least common multiple above " +
                                     u64(std::numeric_limits<std::uint32_t>::max()) +
                                     " (libbiosig's 32-bit samples per record); channel " + u64(k + 1) +
                                     " has " + u64(spr));
    }
  }
  if (bytes_per_record == 0)
    throw DataError("parse", who + ": expected a data record of at least one sample, found 0 samples per "
                                   "record in all " + u64(ns) + " channels");
  if (bytes_per_record > std::numeric_limits<std::uint32_t>::max())
    throw DataError("parse", who + ": expected a data record of at most 4 GiB, the channels announce " +
                                 u64(bytes_per_record) + " bytes per record");

  // --- the data records must fit the file (NRec -1: libbiosig derives it from the file size) ---
  std::uint64_t data_end = head_len;
  if (n_rec >= 0) {
    const auto nr = static_cast<std::uint64_t>(n_rec);
    if (!mul_add(nr, bytes_per_record, head_len, data_end) || data_end > file_size)
      throw DataError("truncated", who + ": the header announces " + u64(nr) + " data records (offset 236) of " +
                                       u64(bytes_per_record) + " bytes after a " + u64(head_len) +
                                       "-byte header (expected a file of at least " +
                                       (data_end > file_size ? u64(data_end) : std::string("2^64")) +
                                       " bytes), found " + u64(file_size) + " bytes");
  }

  // EDF+/BDF+ annotation channels: libbiosig strlen()s their bytes, concatenated over the records,
  // in a buffer it does not terminate (found by fuzz_biosig: a heap read past it). The standard
  // pads every record's annotations with NULs, so the last byte of the last record must be 0.
  if (edf || bdf) {
    // libbiosig derives the record count from the file size for NRec 0 as for -1 (measured).
    const std::uint64_t records = n_rec > 0 ? static_cast<std::uint64_t>(n_rec)
                                            : (file_size - head_len) / bytes_per_record;
    for (std::uint64_t k = 0; k < ns; ++k) {
      const char* label = reinterpret_cast<const char*>(&hdr[256 + 16 * k]);
      if (std::memcmp(label, "EDF Annotations", 15) != 0 && std::memcmp(label, "BDF Annotations", 15) != 0) continue;
      long long spr = 0;
      (void)ascii_int(&hdr[spr_at + 8 * k], 8, spr);  // checked above
      if (spr < 1)
        throw DataError("parse", who + ": channel " + u64(k + 1) + " (annotations): expected samples per record >= 1, found " +
                                     std::to_string(spr));
      if (records == 0) continue;
      const std::uint64_t last = head_len + (records - 1) * bytes_per_record + channel_at[k] +
                                 static_cast<std::uint64_t>(spr) * (edf ? 2 : 3) - 1;
      std::ifstream ain(path, std::ios::binary);
      ain.seekg(static_cast<std::streamoff>(last));
      const int c = ain.get();
      if (c != 0)
        throw DataError("parse", who + ": channel " + u64(k + 1) + " (annotations): expected the last byte of the "
                                     "last record (byte " + u64(last) + ") to be 0 (annotations end with NUL "
                                     "padding), found " + std::to_string(c));
    }
  }

  if (gdf2 && head_len > 256 * (ns + 1)) {  // a GDF 2 without header 3 has nothing more to check
    // Header 3: tag (1 byte, 0 ends the list), value length (3 bytes), value.
    std::uint64_t pos = 256 * (ns + 1);
    while (true) {
      if (pos >= head_len)
        throw DataError("parse", who + ": header 3 (byte " + u64(256 * (ns + 1)) + " on) has no terminating 0 tag "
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
      if (tag == 1) {
        // Event descriptions: libbiosig takes a 0-terminated string, then another while the
        // next byte is not 0, with no bound (valgrind: it reads past the value otherwise). So
        // the list must close with an empty string inside the value. Codes are 0..255, so more
        // descriptions than that cannot be meant (a sanity bound, not a seen overflow).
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
      pos += 4 + len;
    }
  }

  // --- GDF event table: libbiosig reads it when more than 8 bytes follow the data records
  // (not when NRec is -1) and allocates what its count says before reading it ---
  if (gdf && n_rec >= 0 && file_size - data_end > 8) {
    unsigned char ev[8] = {};
    std::ifstream evin(path, std::ios::binary);
    evin.seekg(static_cast<std::streamoff>(data_end));
    evin.read(reinterpret_cast<char*>(ev), sizeof ev);
    if (evin.gcount() != 8)
      throw DataError("truncated", who + ": cannot read the event table header at byte " + u64(data_end));
    const unsigned mode = ev[0];
    // N: uint32 at bytes 4-7 before version 1.94 (bytes 1-3 the table's sampling rate), 24-bit at
    // bytes 1-3 from 1.94 on (bytes 4-7 a float32 sampling rate) -- libbiosig's switch.
    const std::uint64_t n = version < 194 ? le_uint(ev + 4, 4) : le_uint(ev + 1, 3);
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

namespace {
// Both readers: header_out set reads the header alone (every check but the samples' own).
Recording read_checked(const fs::path& path, const BiosigOptions& options, BiosigHeader* header_out);
}  // namespace

Recording read_biosig(const fs::path& path, const BiosigOptions& options) { return read_checked(path, options, nullptr); }

BiosigHeader read_biosig_header(const fs::path& path) {
  BiosigHeader h;
  read_checked(path, BiosigOptions{}, &h);
  return h;
}

namespace {
Recording read_checked(const fs::path& path, const BiosigOptions& options, BiosigHeader* header_out) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw DataError("not_found", path.string() + ": file not found");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", path.string() + ": expected a regular file, found something else");
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) throw DataError("not_found", path.string() + ": cannot read the file size: " + ec.message());
  if (file_size == 0)
    throw DataError("truncated", path.string() + ": expected a biosignal file, found an empty file");

  precheck_header(path, file_size);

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
  if (n_samples > kMaxValues / names.size())
    throw DataError("bad_shape", who + ": the header announces " + std::to_string(n_samples) + " samples x " +
                                     std::to_string(names.size()) + " channels x 8 bytes, expected at most " +
                                     std::to_string(kMaxBiosigSampleBytes) +
                                     " bytes (4 GiB, kMaxBiosigSampleBytes) of samples");

  if (header_out) {
    header_out->srate_hz = hdr->SampleRate;
    header_out->channel_names = names;
    header_out->n_samples = static_cast<std::int64_t>(n_samples);
    header_out->n_events = static_cast<std::int64_t>(hdr->EVENT.N);
    header_out->format = fmt;
    return {};
  }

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
}  // namespace

}  // namespace reach::eeg
