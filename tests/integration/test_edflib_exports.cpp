// The EDF+ and BDF+ biosig_writer makes, read by a third, independent and strict reader:
// EDFlib (Teunis van Beelen's, the library of EDFbrowser; Debian's libedf-dev), which refuses a
// file that breaks the EDF+ specification in any field (edfopen_file_readonly: "format
// errors") and checks every data record's time-keeping TAL. It must find an EDF+/BDF+ file
// (not plain EDF), the subject code in the patient field, the rate, the labels, each sample
// within half a digital step, and every annotation at its onset with its duration and text.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <edflib.h>

#include "reach/eeg/biosig_writer.hpp"
#include "test_util.hpp"

namespace {

using namespace reach::eeg;

Recording recording(std::int64_t n, double srate) {
  Recording r;
  r.srate_hz = srate;
  r.channel_names = {"Pz", "POz", "Oz", "O1"};
  r.data = (reach::testing::gaussian(4, static_cast<int>(n), 11) * 12.0).cast<float>().cast<double>();
  r.events = {{0, 0x2003, 1024, "cue:3"}, {1024, 0x2103, 300, ""}, {2000, 33024, 0, "Label_00"}, {n - 1, 9, 0, "last"}};
  return r;
}

void check_with_edflib(const Recording& r, EegFileFormat f, const std::string& path) {
  SCOPED_TRACE(std::string(to_string(f)) + " " + std::to_string(r.srate_hz) + " Hz " + std::to_string(r.n_samples()));
  write_eeg_file(r, path, f, {"S07", "calibration 3", "uV"});
  const EegRecordLayout layout = eeg_record_layout(r, f);
  edf_hdr_struct h{};
  ASSERT_EQ(edfopen_file_readonly(path.c_str(), &h, EDFLIB_READ_ALL_ANNOTATIONS), 0)
      << "EDFlib refused the file, filetype/error " << h.filetype;
  EXPECT_EQ(h.filetype, f == EegFileFormat::edf ? EDFLIB_FILETYPE_EDFPLUS : EDFLIB_FILETYPE_BDFPLUS);
  EXPECT_STREQ(h.patientcode, "S07");
  EXPECT_STREQ(h.admincode, "calibration 3");  // EDFlib turns the subfield's _ back into spaces
  EXPECT_STREQ(h.patient_name, "X");
  EXPECT_STREQ(h.birthdate, "");
  ASSERT_EQ(h.edfsignals, r.n_channels());  // the annotations signal is not a signal to EDFlib
  EXPECT_EQ(h.datarecords_in_file, layout.n_records);
  for (int k = 0; k < h.edfsignals; ++k) {
    const auto& s = h.signalparam[k];
    std::string label = s.label;
    while (!label.empty() && label.back() == ' ') label.pop_back();
    EXPECT_EQ(label, r.channel_names[static_cast<std::size_t>(k)]);
    EXPECT_EQ(s.smp_in_datarecord, layout.samples_per_record);
    EXPECT_DOUBLE_EQ(s.smp_in_datarecord * 1e7 / static_cast<double>(h.datarecord_duration), r.srate_hz);
    EXPECT_EQ(s.smp_in_file, r.n_samples() + layout.padded_samples);
    std::vector<double> buf(static_cast<std::size_t>(s.smp_in_file));
    ASSERT_EQ(edfread_physical_samples(h.handle, k, static_cast<int>(buf.size()), buf.data()), static_cast<int>(buf.size()));
    const double half_step = (s.phys_max - s.phys_min) / (s.dig_max - s.dig_min) / 2;
    double worst = 0;
    for (Eigen::Index t = 0; t < r.n_samples(); ++t)
      worst = std::max(worst, std::abs(buf[static_cast<std::size_t>(t)] - r.data(k, t)));
    EXPECT_LE(worst, half_step * (1 + 1e-9)) << k;
  }
  ASSERT_EQ(h.annotations_in_file, static_cast<long long>(r.events.size()));
  for (int i = 0; i < static_cast<int>(h.annotations_in_file); ++i) {
    edf_annotation_struct a{};
    ASSERT_EQ(edf_get_annotation(h.handle, i, &a), 0);
    const Event& e = r.events[static_cast<std::size_t>(i)];
    // Onsets in units of 100 ns: within one unit of sample / rate.
    EXPECT_NEAR(static_cast<double>(a.onset), static_cast<double>(e.sample) / r.srate_hz * 1e7, 1.0) << i;
    EXPECT_EQ(std::string(a.annotation), e.label.empty() ? std::to_string(e.code) : e.label) << i;
    if (e.duration_samples > 0)
      EXPECT_NEAR(std::stod(a.duration), static_cast<double>(e.duration_samples) / r.srate_hz, 1e-9) << i;
    else
      EXPECT_STREQ(a.duration, "") << i;
  }
  edfclose_file(h.handle);
}

TEST(EdflibReadsExports, EdfAndBdf_AreEdfPlusWithTheirSamplesAndAnnotations) {
  const reach::testing::TempDir dir("reach_edflib");
  // 158 280 samples at 512 Hz: records of 120 samples (0.234375 s); 2597: 1 s records, padded;
  // 3001 at 300 Hz: onsets that are no finite decimal.
  for (const auto& [n, srate] : {std::pair<std::int64_t, double>{158280, 512.0}, {2597, 512.0}, {3001, 300.0}})
    for (const auto f : {EegFileFormat::edf, EegFileFormat::bdf})
      check_with_edflib(recording(n, srate), f, (dir / (std::string("rec.") + to_string(f))).string());
}

}  // namespace
