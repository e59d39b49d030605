// read_biosig's header precheck: GDF / EDF / BDF headers that announce more than the
// file holds, or absurd values, are refused with a DataError naming the field before libbiosig's
// sopen() allocates what they say. The files are built here byte by byte; each refusal test
// checks for a message only the precheck writes (libbiosig's own would be e.g. "reading GDF
// eventtable failed"), so it fails if the file reaches sopen().
#include <gtest/gtest.h>

#include "test_util.hpp"
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"

namespace fs = std::filesystem;
using reach::DataError;
using namespace reach::eeg;

namespace {

// A fresh directory under the system temp folder, removed with everything in it.
struct TempDir : reach::testing::TempDir {
  TempDir() : reach::testing::TempDir("reach_biosig_precheck") {}
};

using Bytes = std::vector<unsigned char>;

void put_le(Bytes& b, std::size_t at, std::uint64_t v, std::size_t n) {
  if (b.size() < at + n) b.resize(at + n, 0);
  for (std::size_t k = 0; k < n; ++k) b[at + k] = static_cast<unsigned char>(v >> (8 * k));
}
void put_f64(Bytes& b, std::size_t at, double v) {
  std::uint64_t u = 0;
  std::memcpy(&u, &v, 8);
  put_le(b, at, u, 8);
}
void put_str(Bytes& b, std::size_t at, const std::string& s, std::size_t width, char pad = ' ') {
  if (b.size() < at + width) b.resize(at + width, 0);
  for (std::size_t k = 0; k < width; ++k) b[at + k] = static_cast<unsigned char>(k < s.size() ? s[k] : pad);
}
void append_le(Bytes& b, std::uint64_t v, std::size_t n) { put_le(b, b.size(), v, n); }

void write_file(const fs::path& p, const Bytes& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// A small GDF file: int16 channels (scale 1, so sample == stored value), sample s of channel c
// in record r is 100 * c + r * spr + s. Fields can be overwritten after make().
struct Gdf {
  int version = 125;  // x 100: 125 -> "GDF 1.25" (GDF 1 layout), 251 -> "GDF 2.51"
  std::vector<std::uint32_t> spr = {4};
  std::vector<std::uint32_t> type = {};  // default int16 (3) for every channel
  std::int64_t n_rec = 3;
  std::uint32_t dur_num = 1, dur_den = 16;  // GDF 1: record duration 1/16 s (4 samples: 64 Hz)
  double dur_s = 1.0 / 16;                  // GDF 2.51: record duration in seconds
  Bytes header3;                            // GDF 2: tag-length-value block (padded to 256 bytes)
  int ev_mode = 1;
  std::vector<std::uint32_t> ev_pos = {1, 5};
  std::vector<std::uint16_t> ev_typ = {0x8001, 0x800B};
  bool with_events = true;

  Bytes make() const {
    const std::size_t ns = spr.size();
    const bool v1 = version < 190;
    Bytes b;
    const std::string ver = "GDF " + std::to_string(version / 100) + "." +
                            std::to_string(version % 100 / 10) + std::to_string(version % 10);
    put_str(b, 0, ver, 8);
    put_str(b, 8, "X", 80);
    put_str(b, 88, "test", 80);
    std::size_t head_len = 256 * (ns + 1);
    if (v1) {
      put_str(b, 168, "2020010112000000", 16);
      put_le(b, 184, head_len, 8);
      put_le(b, 244, dur_num, 4);
      put_le(b, 248, dur_den, 4);
      put_le(b, 252, ns, 4);
    } else {
      head_len += header3.empty() ? 0 : 256 * ((header3.size() + 255) / 256);
      put_le(b, 184, head_len / 256, 2);
      put_f64(b, 244, dur_s);
      put_le(b, 252, ns, 2);
    }
    put_le(b, 236, static_cast<std::uint64_t>(n_rec), 8);
    b.resize(head_len, 0);
    std::size_t o = 256;
    for (std::size_t c = 0; c < ns; ++c) {
      std::string label = "C";
      label += std::to_string(c + 1);
      put_str(b, o + 16 * c, label, 16);
    }
    o += 16 * ns + 80 * ns;  // labels, transducers
    for (std::size_t c = 0; c < ns; ++c) {
      if (v1) {
        put_str(b, o + 8 * c, "uV", 8, '\0');
      } else {
        put_str(b, o + 6 * c, "uV", 6, '\0');
        put_le(b, o + 6 * ns + 2 * c, 4275, 2);  // µV
      }
    }
    o += 8 * ns;
    for (std::size_t c = 0; c < ns; ++c) {
      put_f64(b, o + 8 * c, -32768);
      put_f64(b, o + 8 * ns + 8 * c, 32767);
      if (v1) {
        put_le(b, o + 16 * ns + 8 * c, static_cast<std::uint64_t>(std::int64_t{-32768}), 8);
        put_le(b, o + 24 * ns + 8 * c, 32767, 8);
      } else {
        put_f64(b, o + 16 * ns + 8 * c, -32768);
        put_f64(b, o + 24 * ns + 8 * c, 32767);
      }
    }
    o += 32 * ns + 80 * ns;  // ranges, prefilter (GDF 2: prefilter + low/high/notch)
    for (std::size_t c = 0; c < ns; ++c) {
      put_le(b, o + 4 * c, spr[c], 4);
      put_le(b, o + 4 * ns + 4 * c, c < type.size() ? type[c] : 3, 4);
    }
    for (std::size_t k = 0; k < header3.size(); ++k) b[256 * (ns + 1) + k] = header3[k];
    for (std::int64_t r = 0; r < n_rec && n_rec < 1000; ++r)
      for (std::size_t c = 0; c < ns; ++c)
        for (std::uint32_t s = 0; s < spr[c]; ++s)
          append_le(b, static_cast<std::uint64_t>(100 * c + r * spr[c] + s), 2);
    if (with_events) {
      const std::size_t n = ev_pos.size();
      b.push_back(static_cast<unsigned char>(ev_mode));
      if (v1) {
        append_le(b, 0, 3);  // event sampling rate: unset (the record rate)
        append_le(b, n, 4);
      } else {
        append_le(b, n, 3);
        std::uint32_t rate = 0;
        const float hz = 64.0f;
        std::memcpy(&rate, &hz, 4);
        append_le(b, rate, 4);
      }
      for (auto p : ev_pos) append_le(b, p, 4);
      for (auto t : ev_typ) append_le(b, t, 2);
      if (ev_mode & 2) {
        for (std::size_t k = 0; k < n; ++k) append_le(b, 0, 2);  // CHN
        for (std::size_t k = 0; k < n; ++k) append_le(b, 2, 4);  // DUR
      }
      if (ev_mode & 4)
        for (std::size_t k = 0; k < n; ++k) append_le(b, 0, 8);  // time stamps
    }
    return b;
  }
};

// Offset of the event table in a Gdf built by make() (after the data records).
std::size_t event_table_at(const Gdf& g, const Bytes& b) {
  std::size_t ev_bytes = 8 + g.ev_pos.size() * (6 + ((g.ev_mode & 2) ? 6 : 0) + ((g.ev_mode & 4) ? 8 : 0));
  return b.size() - (g.with_events ? ev_bytes : 0);
}

using reach::testing::error_of;

#define EXPECT_HAS(msg, part) EXPECT_NE((msg).find(part), std::string::npos) << (msg)

// ------------------------------------------------------------------------------------------------
// Files the precheck must let through unchanged
// ------------------------------------------------------------------------------------------------
TEST(BiosigPrecheck, ValidGdf1_LoadsSamplesAndEvents) {
  TempDir tmp;
  Gdf g;
  g.spr = {4, 4};
  write_file(tmp / "ok.gdf", g.make());
  const Recording rec = read_biosig(tmp / "ok.gdf");
  ASSERT_EQ(rec.n_channels(), 2);
  ASSERT_EQ(rec.n_samples(), 12);
  EXPECT_EQ(rec.srate_hz, 64.0);
  EXPECT_EQ(rec.data(1, 7), 107.0);
  ASSERT_EQ(rec.events.size(), 2u);
  EXPECT_EQ(rec.events[1].code, 0x800B);
  EXPECT_EQ(rec.events[1].sample, 4);  // GDF positions are 1-based
}

TEST(BiosigPrecheck, ValidGdf2WithHeader3AndFloatEventRate_Loads) {
  // From GDF 1.94 on the event count is 24-bit at bytes 1-3 and bytes 4-7 hold a float32 rate
  // (64.0f reads as 1115684864 if taken as a count): the precheck must use the version's layout.
  TempDir tmp;
  Gdf g;
  g.version = 251;
  g.header3 = {6, 5, 0, 0, 'r', 'o', 'o', 't', 0, 0};  // tag 6 (technician), then tag 0
  g.ev_mode = 3;
  write_file(tmp / "v2.gdf", g.make());
  const Recording rec = read_biosig(tmp / "v2.gdf");
  EXPECT_EQ(rec.n_samples(), 12);
  EXPECT_EQ(rec.srate_hz, 64.0);
  ASSERT_EQ(rec.events.size(), 2u);
  EXPECT_EQ(rec.events[0].duration_samples, 2);
}

TEST(BiosigPrecheck, EventModes1To7_AreSizedAsLibbiosigReadsThem) {
  // Mode bit 2 adds CHN + DUR (6 bytes/event), bit 4 an 8-byte time stamp.
  for (int mode : {1, 3, 5, 7}) {
    TempDir tmp;
    Gdf g;
    g.ev_mode = mode;
    write_file(tmp / "m.gdf", g.make());
    EXPECT_EQ(read_biosig(tmp / "m.gdf").events.size(), 2u) << "mode " << mode;
  }
}

TEST(BiosigPrecheck, AtMostEightBytesAfterTheRecords_AreIgnoredLikeLibbiosig) {
  TempDir tmp;
  Gdf g;
  g.with_events = false;
  Bytes b = g.make();
  b.insert(b.end(), {1, 0, 0, 0, 200, 0, 0, 0});  // an 8-byte "table" of 200 events: not read
  write_file(tmp / "tail.gdf", b);
  EXPECT_TRUE(read_biosig(tmp / "tail.gdf").events.empty());
}

// ------------------------------------------------------------------------------------------------
// fuzz_biosig's OOM input: GDF 1.25 whose event table announced 3224474624 events; libbiosig
// reallocs 8 + 6 N bytes (computed in 32 bits: 2.0 GiB) before reading them.
// ------------------------------------------------------------------------------------------------
TEST(BiosigPrecheck, FuzzFoundOom_EventCountOf3224474624_IsRefusedNamingTheCount) {
  TempDir tmp;
  Gdf g;
  Bytes b = g.make();
  const std::size_t at = event_table_at(g, b);
  put_le(b, at + 4, 3224474624u, 4);  // GDF 1: N is the uint32 at bytes 4-7 of the table
  write_file(tmp / "oom.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "oom.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "oom.gdf (GDF)");
  EXPECT_HAS(msg, "the event table at byte " + std::to_string(at) + " announces 3224474624 events");
  EXPECT_HAS(msg, "expected at most 16777215");
}

TEST(BiosigPrecheck, FuzzFoundOom_EventTableLongerThanTheFile_IsRefusedNamingBothSizes) {
  TempDir tmp;
  Gdf g;
  Bytes b = g.make();
  put_le(b, event_table_at(g, b) + 4, 100000, 4);
  write_file(tmp / "short.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "short.gdf"); }, "data.truncated");
  EXPECT_HAS(msg, "announces 100000 events of 6 bytes (mode 1), expected 600008 bytes after the data records, found 20");
}

TEST(BiosigPrecheck, FuzzFoundOom_EventTableOfMode7_NeedsTwentyBytesPerEvent) {
  TempDir tmp;
  Gdf g;
  g.ev_mode = 7;
  Bytes b = g.make();
  b.pop_back();  // one byte short of 8 + 2 x 20
  write_file(tmp / "m7.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "m7.gdf"); }, "data.truncated");
  EXPECT_HAS(msg, "2 events of 20 bytes (mode 7), expected 48 bytes after the data records, found 47");
}

TEST(BiosigPrecheck, FuzzFoundOom_EventTableMode0_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.ev_mode = 0;  // the OOM input's mode byte; not a GDF mode
  write_file(tmp / "m0.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "m0.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "expected event table mode 1, 3, 5 or 7");
  EXPECT_HAS(msg, "found 0");
}

TEST(BiosigPrecheck, FuzzFoundOom_NoSamplesPerRecord_IsRefused) {
  // The OOM input's single channel had SPR 0: 0 bytes per record put the table right after the header.
  TempDir tmp;
  Gdf g;
  g.spr = {0};
  write_file(tmp / "spr0.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "spr0.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "found 0 samples per record in all 1 channels");
}

TEST(BiosigPrecheck, FuzzFoundOom_RecordCountOfSpaces_IsRefusedNamingRecordsAndSizes) {
  TempDir tmp;
  Gdf g;
  g.spr = {1};
  Bytes b = g.make();
  put_le(b, 236, 0x2020202020202020ull, 8);  // the OOM input's NRec: eight ASCII spaces
  write_file(tmp / "nrec.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "nrec.gdf"); }, "data.truncated");
  EXPECT_HAS(msg, "announces 2314885530818453536 data records (offset 236) of 2 bytes after a 512-byte header");
  EXPECT_HAS(msg, "expected a file of at least 4629771061636907584 bytes), found " +
                      std::to_string(b.size()) + " bytes");
}

TEST(BiosigPrecheck, RecordCountOverflowingSixtyFourBits_IsRefused) {
  TempDir tmp;
  Gdf g;
  Bytes b = g.make();
  put_le(b, 236, std::uint64_t{1} << 62, 8);
  write_file(tmp / "nrec64.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "nrec64.gdf"); }, "data.truncated");
  EXPECT_HAS(msg, "at least 2^64 bytes");
}

TEST(BiosigPrecheck, NegativeRecordCountOtherThanMinusOne_IsRefused) {
  TempDir tmp;
  Gdf g;
  Bytes b = g.make();
  put_le(b, 236, static_cast<std::uint64_t>(std::int64_t{-2}), 8);
  write_file(tmp / "neg.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "neg.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "number of data records (offset 236) to be -1 or more, found -2");
}

TEST(BiosigPrecheck, FuzzFoundOom_RecordDurationWithZeroDenominator_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.dur_num = 57024;  // the OOM input's duration field
  g.dur_den = 0;
  write_file(tmp / "dur.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "dur.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "duration of a data record");
  EXPECT_HAS(msg, "found 57024/0");
}

TEST(BiosigPrecheck, FuzzFoundOom_UnknownDataType_IsRefusedNamingChannelAndType) {
  TempDir tmp;
  Gdf g;
  g.spr = {4, 4};
  g.type = {3, 0xC02B2920u};  // the OOM input's type field (bytes of a float64 sample)
  write_file(tmp / "typ.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "typ.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "channel 2: expected a GDF data type 1-8 (integers), 16 (float32) or 17 (float64), found 3224054048");
}

TEST(BiosigPrecheck, DraftVersion193_IsRefused) {
  // libbiosig reads 1.93 with the GDF 2 header but the GDF 1 event table: a GDF 2 file relabelled
  // 1.93 has its float32 event rate read as 1.1e9 events.
  TempDir tmp;
  Gdf g;
  g.version = 193;
  write_file(tmp / "v193.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "v193.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "found the draft version 1.93");
}

TEST(BiosigPrecheck, SamplesPerRecordWhoseLcmOverflowsThirtyTwoBits_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.spr = {65537, 65539};  // primes: lcm 4295229443 > 2^32 - 1
  g.type = {1, 1};
  g.n_rec = 1;
  g.with_events = false;
  Bytes b = g.make();
  b.resize(512 + 256 + 65537 + 65539, 0);  // make() writes int16 samples; size for int8
  write_file(tmp / "lcm.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "lcm.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "least common multiple above 4294967295");
  EXPECT_HAS(msg, "channel 2 has 65539");
}

TEST(BiosigPrecheck, SampleMatrixAboveFourGiB_IsRefusedBeforeSread) {
  // 1 record, lcm(65521, 65537) = 4294049777 samples x 2 channels x 8 bytes = 64 GiB of doubles
  // from a 128 KiB file.
  TempDir tmp;
  Gdf g;
  g.spr = {65521, 65537};
  g.type = {1, 1};
  g.n_rec = 1;
  g.with_events = false;
  Bytes b = g.make();
  b.resize(768 + 65521 + 65537, 0);
  write_file(tmp / "big.gdf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "big.gdf"); }, "data.bad_shape");
  EXPECT_HAS(msg, "4294049777 samples x 2 channels x 8 bytes, expected at most 4294967296 bytes");
  static_assert(kMaxBiosigSampleBytes == 4294967296ull);
}

// ------------------------------------------------------------------------------------------------
// GDF 2 header 3 (tag, 24-bit length, value; tag 0 ends the list)
// ------------------------------------------------------------------------------------------------
TEST(BiosigPrecheck, Header3TagRunningPastTheHeader_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.version = 251;
  g.header3 = {6, 0xFF, 0xFF, 0xFF, 'x', 0};  // libbiosig 2.5 segfaults on this one
  write_file(tmp / "tlv.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "tlv.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "header 3 tag 6 at byte 512 announces 16777215 bytes, the header has 252 left");
}

// Found with valgrind (ASan cannot see into the uninstrumented library): libbiosig reads the
// event descriptions of tag 1 as 0-terminated strings, one more while the next byte is not 0,
// with no bound, so every list that does not close with an empty string inside the value made
// it read past its copy of the value.
TEST(BiosigPrecheck, ValgrindFoundOverRead_Tag1EventListNotClosedByAnEmptyString_IsRefused) {
  const std::vector<Bytes> values = {
      {'a', 'b', 'c', 0, 'e', 'f', 'g', 0},  // two strings, no closing empty one: read at byte 8
      {'a', 'b', 'c', 'd'},                  // no terminator at all: strlen runs off
      {0},                                   // one empty string: the next byte is read
      {}};
  for (const Bytes& v : values) {
    TempDir tmp;
    Gdf g;
    g.version = 251;
    g.header3 = {1, static_cast<unsigned char>(v.size()), 0, 0};
    g.header3.insert(g.header3.end(), v.begin(), v.end());
    g.header3.push_back(0);  // tag 0 ends header 3
    write_file(tmp / "tag1.gdf", g.make());
    const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "tag1.gdf"); }, "data.parse");
    EXPECT_HAS(msg, "header 3 tag 1 (event descriptions) at byte 512 does not end its list with an empty string inside its " +
                        std::to_string(v.size()) + " bytes");
  }
}

TEST(BiosigPrecheck, Tag1EventListClosedByAnEmptyString_Loads) {
  for (const Bytes& v : std::vector<Bytes>{{'a', 'b', 'c', 0, 'e', 'f', 'g', 0, 0}, {0, 0}}) {
    TempDir tmp;
    Gdf g;
    g.version = 251;
    g.header3 = {1, static_cast<unsigned char>(v.size()), 0, 0};
    g.header3.insert(g.header3.end(), v.begin(), v.end());
    g.header3.push_back(0);
    write_file(tmp / "tag1.gdf", g.make());
    EXPECT_EQ(read_biosig(tmp / "tag1.gdf").n_samples(), 12);
  }
}

TEST(BiosigPrecheck, Tag1WithMoreDescriptionsThanEventCodes_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.version = 251;
  Bytes v;
  for (int k = 0; k < 300; ++k) v.insert(v.end(), {'e', 0});
  v.push_back(0);
  g.header3 = {1, static_cast<unsigned char>(v.size() & 0xFF), static_cast<unsigned char>(v.size() >> 8), 0};
  g.header3.insert(g.header3.end(), v.begin(), v.end());
  g.header3.push_back(0);
  write_file(tmp / "tag1.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "tag1.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "header 3 tag 1 lists 300 event descriptions, more than the 256 event codes they can name");
}

TEST(BiosigPrecheck, Header3WithoutTerminatingTag_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.version = 251;
  g.header3 = {6, 252, 0, 0};  // fills the 256-byte block exactly: libbiosig reads one tag past it
  g.header3.resize(256, 'a');
  write_file(tmp / "noend.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "noend.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "has no terminating 0 tag before the end of the 768-byte header");
}

TEST(BiosigPrecheck, Header3IpAddressLongerThanSixteenBytes_IsRefused) {
  // libbiosig copies tag 5 into its 16-byte IPaddr field: 252 bytes overwrote NS and HeadLen.
  TempDir tmp;
  Gdf g;
  g.version = 251;
  g.header3 = {5, 24, 0, 0};
  g.header3.resize(4 + 24 + 1, 1);
  g.header3.back() = 0;
  write_file(tmp / "ip.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "ip.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "header 3 tag 5 (IP address) announces 24 bytes, expected at most 16");
}

TEST(BiosigPrecheck, Header3ManufacturerLongerThan128Bytes_IsRefused) {
  TempDir tmp;
  Gdf g;
  g.version = 251;
  g.header3 = {3, 140, 0, 0};
  g.header3.resize(4 + 140, 'M');
  g.header3.back() = 0;
  g.header3.push_back(0);
  write_file(tmp / "manuf.gdf", g.make());
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "manuf.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "header 3 tag 3 (manufacturer) announces 140 bytes, expected at most 128");
}

// ------------------------------------------------------------------------------------------------
// EDF / BDF and compressed files
// ------------------------------------------------------------------------------------------------
Bytes edf_header(std::size_t ns, const std::string& n_rec, const std::string& spr) {
  Bytes b;
  put_str(b, 0, "0", 8);
  put_str(b, 8, "X X X X", 80);
  put_str(b, 88, "Startdate 01-JAN-2020 X X X", 80);
  put_str(b, 168, "01.01.2012.00.00", 16);
  put_str(b, 184, std::to_string(256 * (ns + 1)), 8);
  put_str(b, 192, "", 44);
  put_str(b, 236, n_rec, 8);
  put_str(b, 244, "1", 8);
  put_str(b, 252, std::to_string(ns), 4);
  std::size_t o = 256;
  const auto each = [&](std::size_t width, const std::string& v) {
    for (std::size_t c = 0; c < ns; ++c) put_str(b, o + width * c, v, width);
    o += width * ns;
  };
  each(16, "Cz");
  each(80, "AgAgCl");
  each(8, "uV");
  each(8, "-3276.8");
  each(8, "3276.7");
  each(8, "-32768");
  each(8, "32767");
  each(80, "");
  each(8, spr);
  each(32, "");
  return b;
}

TEST(BiosigPrecheck, EdfAnnouncingMoreRecordsThanTheFileHolds_IsRefusedBeforeLibbiosig) {
  TempDir tmp;
  Bytes b = edf_header(1, "99999999", "128");
  b.resize(b.size() + 2 * 128 * 3, 0);  // 3 records present
  write_file(tmp / "long.edf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "long.edf"); }, "data.truncated");
  EXPECT_HAS(msg, "long.edf (EDF): the header announces 99999999 data records (offset 236) of 256 bytes");
  EXPECT_HAS(msg, "found 1280 bytes");
}

TEST(BiosigPrecheck, EdfNonNumericSamplesPerRecord_IsRefusedNamingTheField) {
  TempDir tmp;
  Bytes b = edf_header(1, "1", "12x");
  b.resize(b.size() + 256, 0);
  write_file(tmp / "spr.edf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "spr.edf"); }, "data.parse");
  EXPECT_HAS(msg, "channel 1: expected samples per record >= 0 at offset 472, found '12x     '");
}

TEST(BiosigPrecheck, ValidEdfThroughThePrecheck_Loads) {
  TempDir tmp;
  Bytes b = edf_header(1, "2", "4");
  for (int s = 0; s < 8; ++s) append_le(b, static_cast<std::uint64_t>(s), 2);
  write_file(tmp / "ok.edf", b);
  const Recording rec = read_biosig(tmp / "ok.edf");
  EXPECT_EQ(rec.n_samples(), 8);
  EXPECT_EQ(rec.srate_hz, 4.0);
}

// EDF+ with Oz (SPR 4) and an annotation channel (SPR 8): 24-byte records after a 768-byte
// header, the annotations at bytes 8-23 of a record. `tail_of_last_record` is the last
// record's annotation block.
Bytes edf_plus(const std::string& tail_of_last_record, const std::string& annot_spr = "8") {
  Bytes b = edf_header(2, "2", "4");
  put_str(b, 192, "EDF+C", 44);
  put_str(b, 256 + 16, "EDF Annotations", 16);
  put_str(b, 256 + 216 * 2 + 8, annot_spr, 8);
  for (int r = 0; r < 2; ++r) {
    for (int s = 0; s < 4; ++s) append_le(b, static_cast<std::uint64_t>(4 * r + s), 2);
    std::string tal = r == 0 ? std::string("+0\x14\x14\0", 5) : tail_of_last_record;
    tal.resize(16, '\0');
    b.insert(b.end(), tal.begin(), tal.end());
  }
  return b;
}

TEST(BiosigPrecheck, ValidEdfPlusAnnotations_Load) {
  TempDir tmp;
  write_file(tmp / "plus.edf", edf_plus(std::string("+1\x14\x14\0", 5)));
  EXPECT_EQ(read_biosig(tmp / "plus.edf").n_samples(), 8);
}

TEST(BiosigPrecheck, FuzzFoundHeapOverread_EdfPlusAnnotationsWithoutFinalNul_AreRefused) {
  // libbiosig strlen()s the concatenated annotation bytes in an unterminated buffer.
  TempDir tmp;
  write_file(tmp / "nonul.edf", edf_plus(std::string(16, ' ')));
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "nonul.edf"); }, "data.parse");
  EXPECT_HAS(msg, "channel 2 (annotations): expected the last byte of the last record (byte 815) to be 0");
  EXPECT_HAS(msg, "found 32");
}

TEST(BiosigPrecheck, FuzzFoundHeapOverread_EdfPlusWithZeroRecordCount_ChecksTheRecordsTheFileHolds) {
  // NRec 0, like -1, makes libbiosig count the records in the file (here 2).
  TempDir tmp;
  Bytes b = edf_plus(std::string(16, ' '));
  put_str(b, 236, "0", 8);
  write_file(tmp / "n0.edf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "n0.edf"); }, "data.parse");
  EXPECT_HAS(msg, "expected the last byte of the last record (byte 815) to be 0");
}

TEST(BiosigPrecheck, EdfPlusAnnotationChannelWithoutSamples_IsRefused) {
  TempDir tmp;
  Bytes b = edf_plus(std::string("+1\x14\x14\0", 5), "0");
  b.resize(768 + 2 * 8);  // records of Oz only
  write_file(tmp / "annot0.edf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "annot0.edf"); }, "data.parse");
  EXPECT_HAS(msg, "channel 2 (annotations): expected samples per record >= 1, found 0");
}

TEST(BiosigPrecheck, FuzzFoundNullFread_AlphaTraceMagicInsideAnEdfOrGdfHeader_IsRefused) {
  // libbiosig's sniffing finds "ALPHA-TRACE-MEDICAL" in the first ~4 KiB before the EDF/GDF magic,
  // then freads an Alpha-Trace sibling file it could not open.
  TempDir tmp;
  Bytes edf = edf_plus(std::string("+1\x14\x14\0", 5));
  put_str(edf, 88 + 40, "ALPHA-TRACE-MEDICAL", 19);
  write_file(tmp / "alpha.edf", edf);
  std::string msg = error_of<DataError>([&] { read_biosig(tmp / "alpha.edf"); }, "data.parse");
  EXPECT_HAS(msg, "expected no Alpha-Trace magic 'ALPHA-TRACE-MEDICAL' in the first 816 bytes, found it at byte 128");
  Gdf g;
  Bytes gdf = g.make();
  put_str(gdf, 146, "ALPHA-TRACE-MEDICAL", 19);
  write_file(tmp / "alpha.gdf", gdf);
  msg = error_of<DataError>([&] { read_biosig(tmp / "alpha.gdf"); }, "data.parse");
  EXPECT_HAS(msg, "found it at byte 146");
}

TEST(BiosigPrecheck, FuzzFoundNullStrlen_EdfPlusPatientFieldOfTwoSubfields_IsRefused) {
  TempDir tmp;
  Bytes b = edf_plus(std::string("+1\x14\x14\0", 5));
  put_str(b, 8, "X XXX", 80);
  write_file(tmp / "pat.edf", b);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "pat.edf"); }, "data.parse");
  EXPECT_HAS(msg, "expected the EDF+ patient field (offset 8) to hold 'code sex birthdate name', found 2 subfields: 'X XXX'");
}

TEST(BiosigPrecheck, FuzzFoundNullStrlen_EdfPlusStartdateWithoutDate_IsRefused) {
  TempDir tmp;
  for (const std::string rec : {"Startdate", "Startdate 1", "Startdate 01%JAN-2020 X X X"}) {
    Bytes b = edf_plus(std::string("+1\x14\x14\0", 5));
    put_str(b, 88, rec, 80);
    write_file(tmp / "rec.edf", b);
    const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "rec.edf"); }, "data.parse");
    EXPECT_HAS(msg, "expected the EDF+ recording field (offset 88) to give 'Startdate dd-MMM-yyyy'");
  }
  // The same subfields in a plain EDF (no "EDF+" at offset 192) are not parsed by libbiosig.
  Bytes plain = edf_header(1, "1", "4");
  put_str(plain, 8, "X X", 80);
  put_str(plain, 88, "Startdate 1", 80);
  plain.resize(plain.size() + 8, 0);
  write_file(tmp / "plain.edf", plain);
  EXPECT_EQ(read_biosig(tmp / "plain.edf").n_samples(), 4);
}

TEST(BiosigPrecheck, GzipCompressedFile_IsRefusedBeforeLibbiosig) {
  TempDir tmp;
  write_file(tmp / "z.gdf.gz", Bytes{0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 1, 2, 3});
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "z.gdf.gz"); }, "data.parse");
  EXPECT_HAS(msg, "gzip-compressed file: decompress it first");
}

}  // namespace
