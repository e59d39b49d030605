// The study is reproducible: the same seed gives bit-identical report data (CSVs, report.md,
// figures), whatever the number of worker threads; another seed gives other data. A reduced
// protocol (2 single targets, 1 multi-target trial per method) keeps it quick.
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"
#include "reach/study/report.hpp"

namespace {

using namespace reach::study;
namespace fs = std::filesystem;

// Every file of the written report directory: relative path → bytes.
std::map<std::string, std::string> run_and_read(std::uint64_t seed, int jobs, const std::string& tag) {
  StudyConfig cfg;
  cfg.subjects = 2;
  cfg.seed = seed;
  cfg.jobs = jobs;
  cfg.single_targets = 2;
  cfg.multi_trials = 1;
  int last_done = 0, total = 0;
  cfg.progress = [&](int d, int t) {
    EXPECT_EQ(d, last_done + 1);  // serialised, in order
    last_done = d;
    total = t;
  };
  const StudyResult r = run_study(cfg);
  EXPECT_EQ(last_done, 14);
  EXPECT_EQ(total, 14);
  ReportInputs in;
  in.subjects = r.all_subjects();
  in.trials = r.all_trials();
  in.steps = r.all_steps();
  in.features_subject = r.subjects[0].info.subject;
  in.features_high = r.subjects[0].features_high;
  in.features_low = r.subjects[0].features_low;
  const fs::path dir = fs::temp_directory_path() / ("reach_study_det_" + std::to_string(::getpid()) + "_" + tag);
  write_report(dir.string(), in, analyse(in.trials));
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream f(e.path(), std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    files[fs::relative(e.path(), dir).string()] = s.str();
  }
  fs::remove_all(dir);
  return files;
}

TEST(StudyDeterminism, SameSeed_OneOrTwoThreads_BitIdenticalReportData) {
  const auto a = run_and_read(7, 2, "a");
  const auto b = run_and_read(7, 2, "b");
  const auto c = run_and_read(7, 1, "c");
  ASSERT_GE(a.size(), 9u);  // report.md, 3 CSVs, ≥ 5 figures
  for (const char* f : {"report.md", "trials.csv", "steps.csv", "subjects.csv", "figures/fig7_trajectories.svg",
                        "figures/fig7_trajectories.png"})
    EXPECT_TRUE(a.count(f)) << f;
  EXPECT_GT(a.at("steps.csv").size(), 1000u);
  for (const auto& [name, bytes] : a) {
    EXPECT_EQ(bytes, b.at(name)) << name << " differs between two runs";
    EXPECT_EQ(bytes, c.at(name)) << name << " differs between --jobs 2 and --jobs 1";
  }
  const auto other = run_and_read(8, 2, "d");
  EXPECT_NE(other.at("trials.csv"), a.at("trials.csv"));
}

}  // namespace
