#include "reach/eeg/biosig_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "biosig_header.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

// ISO/IEEE 11073 codes of the units GDF stores (biosig's PhysDimCode): volt 4256, with the
// SI prefix in the low 5 bits (milli 18, micro 19).
std::uint16_t unit_code(const std::string& unit) {
  if (unit == "uV") return 4256 + 19;
  if (unit == "mV") return 4256 + 18;
  if (unit == "V") return 4256;
  throw InvalidArgument("GdfWriteOptions::physical_unit", "'" + unit + "'", "uV | mV | V");
}

void copy_text(char* dst, std::size_t capacity, const std::string& src) {
  const std::size_t n = std::min(capacity, src.size());
  std::memcpy(dst, src.data(), n);
  dst[n] = '\0';
}

}  // namespace

void write_gdf(const Recording& rec, const fs::path& path, const GdfWriteOptions& options) {
  const int ns = rec.n_channels();
  const auto n = rec.n_samples();
  if (ns <= 0 || ns > 0xFFFF) throw InvalidArgument("recording channels", std::to_string(ns), "1..65535");
  if (!(std::isfinite(rec.srate_hz) && rec.srate_hz > 0)) throw InvalidArgument("recording srate_hz", std::to_string(rec.srate_hz), "> 0");
  if (static_cast<int>(rec.channel_names.size()) != ns)
    throw InvalidArgument("recording channel_names", std::to_string(rec.channel_names.size()) + " names",
                          "one per channel (" + std::to_string(ns) + ")");
  for (const auto& e : rec.events)
    if (e.code < 0 || e.code > 0xFFFF || e.sample < 0 || e.sample > 0xFFFFFFFFLL || e.duration_samples < 0 ||
        e.duration_samples > 0xFFFFFFFFLL)
      throw InvalidArgument("recording event", "code " + std::to_string(e.code) + " at sample " + std::to_string(e.sample),
                            "codes 0..65535 at samples 0..2^32-1 (GDF event table)");
  const std::uint16_t unit = unit_code(options.physical_unit);

  detail::HdrPtr h(constructHDR(static_cast<unsigned>(ns), static_cast<unsigned>(rec.events.size())));
  if (!h) throw DataError("write_failed", path.string() + ": libbiosig could not allocate a header");
  HDRTYPE* hdr = h.get();
  hdr->TYPE = GDF;
  hdr->VERSION = 2.51f;
  hdr->SampleRate = rec.srate_hz;
  hdr->SPR = 1;  // one sample per record: any length, no padding
  hdr->NRec = static_cast<nrec_t>(n);
  hdr->FLAG.UCAL = 0;
  hdr->FLAG.ROW_BASED_CHANNELS = 0;  // swrite takes one column per channel: data[sample + n * channel]
  hdr->FLAG.ANONYMOUS = 1;
  copy_text(hdr->Patient.Id, MAX_LENGTH_PID, options.subject_code);
  copy_text(hdr->ID.Recording, MAX_LENGTH_RID, options.recording_id);
  hdr->T0 = 0;  // no start time: it is not needed to read the data back and may identify a visit
  // float32 holds the samples exactly; the physical range is the data's own, so a reader that
  // checks DigMin/DigMax (overflow detection) finds every sample inside it.
  for (int k = 0; k < ns; ++k) {
    CHANNEL_TYPE& c = hdr->CHANNEL[k];
    const double lo = n > 0 ? rec.data.row(k).minCoeff() : -1.0, hi = n > 0 ? rec.data.row(k).maxCoeff() : 1.0;
    const double bound = std::max({std::abs(lo), std::abs(hi), 1.0});
    copy_text(c.Label, MAX_LENGTH_LABEL, rec.channel_names[static_cast<std::size_t>(k)]);
    copy_text(c.Transducer, MAX_LENGTH_TRANSDUCER, "EEG electrode");
    c.OnOff = 1;
    c.LeadIdCode = 0;
    c.PhysDimCode = unit;
    c.GDFTYP = 16;  // float32
    c.SPR = 1;
    c.PhysMin = c.DigMin = -bound;
    c.PhysMax = c.DigMax = bound;
    c.Cal = 1.0;
    c.Off = 0.0;
    c.LowPass = c.HighPass = c.Notch = NAN;
    c.XYZ[0] = c.XYZ[1] = c.XYZ[2] = 0.0f;
    c.Impedance = NAN;
  }
  hdr->EVENT.SampleRate = rec.srate_hz;
  hdr->EVENT.N = static_cast<uint32_t>(rec.events.size());
  for (std::size_t i = 0; i < rec.events.size(); ++i) {
    const Event& e = rec.events[i];
    hdr->EVENT.TYP[i] = static_cast<uint16_t>(e.code);
    hdr->EVENT.POS[i] = static_cast<uint32_t>(e.sample);
    hdr->EVENT.DUR[i] = static_cast<uint32_t>(e.duration_samples);
    hdr->EVENT.CHN[i] = 0;
  }

  std::error_code ec;
  fs::remove(path, ec);
  if (sopen(path.c_str(), "w", hdr) == nullptr || biosig_check_error(hdr) != 0) {
    const char* msg = biosig_get_errormsg(hdr);
    throw DataError("write_failed", path.string() + ": libbiosig cannot create the GDF file" +
                                        (msg != nullptr ? std::string(": ") + msg : std::string()));
  }
  const Eigen::MatrixXd columns = rec.data.transpose();  // (samples, channels), column-major
  const std::size_t written = n > 0 ? swrite(columns.data(), static_cast<std::size_t>(n), hdr) : 0;
  const bool write_ok = written == static_cast<std::size_t>(n) && biosig_check_error(hdr) == 0;
  const int closed = sclose(hdr);
  if (!write_ok || closed != 0)
    throw DataError("write_failed", path.string() + ": libbiosig wrote " + std::to_string(written) + " of " +
                                        std::to_string(n) + " samples");
}

}  // namespace reach::eeg
