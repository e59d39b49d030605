#pragma once
// A recording written as GDF, EDF+ or BDF+, by this system itself (not through libbiosig, whose
// GDF 2.51 MNE refuses and whose EDF carries no annotations), to the formats' specifications:
//
// GDF 2.20 (Schlögl, "GDF - a general data format for biosignals"): no header 3 (header length
//   256 x (1 + channels)), record duration as two uint32 (seconds = num / den), float32 samples
//   in the recording's units (exact for the float32 data of this system's sources; other values
//   are rounded to the nearest float32), PhysDimCode 4275 (µV), 4274 (mV) or 4256 (V), physical
//   range = digital range = [-B, B] with B the channel's largest |sample| (1 for an all-zero
//   channel), so the scaling is exactly 1; an event table of mode 3 (TYP = Event::code, POS =
//   Event::sample + 1: the file is 1-based, libbiosig's and MNE's readers subtract 1, DUR, CHN
//   0) with the event sampling rate set. No start time, no birth date.
// EDF+ (Kemp & Olivan 2003) / BDF+ (the same with 24-bit samples, 0xFF "BIOSEMI", "BDF+C" and
//   "BDF Annotations"): int16 / int24 samples; each channel's physical range is [-B, B] with B
//   the smallest decimal of at most 7 characters >= its largest |sample| (1 for an all-zero
//   channel) and the digital range symmetric ([-32767, 32767], [-8388607, 8388607]), so 0 is
//   stored exactly and every sample is within half a digital step (B / 32767 or B / 8388607)
//   of its value. The last signal is the annotations signal: in every data record the
//   time-keeping TAL "+<record start>" first, then one TAL per event whose sample falls in the
//   record (events at or past the last sample go into the last record): onset in seconds from
//   the file start ("+1.5"; exact when the rate's period is a finite decimal, else 10 decimals
//   rounded up, so that a reader that truncates onset x rate still finds the sample), duration
//   ("\x15<seconds>") when > 0, text = Event::label, or the code in decimal when the label is
//   empty. Header: version, patient "<subject code> X X X" (code, sex, birth date, name per
//   EDF+; spaces in the code become '_'), recording "Startdate X <recording id> X X", start
//   date 01.01.85 and time 00.00.00 (EDF+'s "unknown"), "EDF+C" / "BDF+C". No user name, no
//   birth date, no date of the visit.
//
// Data records. Each holds the same number of samples (samples per record, SPR) of every
// channel. Readers compute the rate as SPR / duration, so a duration that is a binary fraction
// of a second (exact as a double) is preferred: 205 samples in 0.82 s at 250 Hz read back as
// 250.00000000000003 in libbiosig and MNE; failing that, one for which SPR / duration and
// SPR x den / num both come out as the rate.
// GDF: the largest divisor of the recording's length that is at most 1 s of samples and
//   lasts a binary fraction of a second, else the largest that gives the rate back, else the
//   largest: the data are never padded (at worst SPR = 1 when the length is prime).
// EDF/BDF (whose record duration is an 8-character decimal): the same among the divisors of at
//   least 0.1 s whose duration is an exact decimal of at most 8 characters (e.g. 120 samples at
//   512 Hz: 0.234375 s). When there is none, records of 1 s (the shortest whole number of
//   seconds holding whole samples, for a rate that is not a whole number of Hz) and the LAST
//   RECORD IS PADDED WITH ZEROS: a reader then sees up to one record of samples (all 0) after
//   the recording's end. eeg_record_layout() says which.
// Every format writes path + ".part" and renames it to path at the end (replacing what was
// there), so a reader never sees half a file; the .part is removed when writing fails.
#include <cstdint>
#include <filesystem>
#include <string>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

enum class EegFileFormat { gdf, edf, bdf };

// "gdf" | "edf" | "bdf" (also the file extension, without the dot).
const char* to_string(EegFileFormat format);
// From "gdf" | "edf" | "bdf" (case-sensitive); InvalidArgument naming "format" otherwise.
EegFileFormat eeg_file_format_from(const std::string& name);

struct EegFileOptions {
  std::string subject_code;          // the subject's code only: no name, no birth date (<= 66 characters)
  std::string recording_id;          // e.g. "calibration recording 12" (<= 64 characters)
  std::string physical_unit = "uV";  // of every channel: uV | mV | V
};

// How a recording is cut into the file's data records.
struct EegRecordLayout {
  std::int64_t samples_per_record = 0;
  std::int64_t n_records = 0;
  std::int64_t padded_samples = 0;  // zeros after the recording's end in the last record (EDF/BDF only)
  std::string record_duration;      // seconds: "0.234375" (EDF/BDF field), "120/512" (GDF ratio)
};

// The layout write_eeg_file uses; throws what write_eeg_file throws for the rate and length.
EegRecordLayout eeg_record_layout(const Recording& recording, EegFileFormat format);

// Writes path (replaced if it exists). Throws InvalidArgument, naming what, for what the format
// cannot hold: no channels or samples, channel names that are not 1-16 printable ASCII
// characters without leading or trailing space, a rate that is not finite and > 0 or has more
// than 6 decimals, NaN or infinite samples, values beyond float32 (GDF) or a range that does
// not fit 8 characters (EDF/BDF: |sample| >= 9999999.5), negative event samples or durations,
// GDF event codes outside 0..65535 or samples/durations beyond 32 bits, EDF+/BDF+ event labels
// with control characters (the TAL separators) or invalid UTF-8, a subject code or recording id
// that is not printable ASCII or too long, a unit other than uV | mV | V. DataError
// "data.write_failed" naming the file when it cannot be written.
void write_eeg_file(const Recording& recording, const std::filesystem::path& path, EegFileFormat format,
                    const EegFileOptions& options = {});

// The service's GDF export: write_eeg_file(recording, path, EegFileFormat::gdf, ...).
struct GdfWriteOptions {
  std::string subject_code;      // the subject's code only: no name, no birth date
  std::string recording_id;      // e.g. "calibration 12"
  std::string physical_unit = "uV";  // of every channel: uV | mV | V
};
void write_gdf(const Recording& recording, const std::filesystem::path& path, const GdfWriteOptions& options = {});

}  // namespace reach::eeg
