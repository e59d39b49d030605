#include "reach/study/gaze.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>

#include "reach/study/svg.hpp"

namespace reach::study {
namespace {

int method_index(const std::string& m) { return m == "proposed" ? 0 : m == "dav" ? 1 : m == "dv" ? 2 : -1; }

double median(std::vector<int> v) {
  if (v.empty()) return GazeSummary::kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string num(double v, int decimals) { return std::isnan(v) ? "–" : svg::fmt(v, decimals); }

}  // namespace

GazeSummary summarise_gaze(const std::vector<StepRow>& steps) {
  GazeSummary g;
  using Key = std::tuple<std::string, std::string, std::string, int, int>;
  std::map<Key, std::vector<int>> trial_gaze;  // the stimuli looked at, in step order
  std::array<std::array<double, 2>, 3> d_steady{}, d_switch{}, correct{}, d_correct{};
  for (const auto& s : steps) {
    const int m = method_index(s.method);
    if (m < 0) continue;
    if (s.gaze >= 0 || s.gaze_changes > 0) g.any = true;
    trial_gaze[{s.subject, s.method, s.task, s.trial_index, s.attempt}].push_back(s.gaze);
    if (s.cls < 0 || s.gaze < 0) continue;
    const int dim = s.gaze % 2;
    auto& sp = g.split[static_cast<std::size_t>(m)][static_cast<std::size_t>(dim)];
    if (s.gaze_changes == 0) {
      ++sp.n_steady;
      d_steady[static_cast<std::size_t>(m)][static_cast<std::size_t>(dim)] += s.d;
      if (s.cls == s.gaze / 2) {
        correct[static_cast<std::size_t>(m)][static_cast<std::size_t>(dim)] += 1;
        d_correct[static_cast<std::size_t>(m)][static_cast<std::size_t>(dim)] += s.d;
      }
    } else {
      ++sp.n_switch;
      d_switch[static_cast<std::size_t>(m)][static_cast<std::size_t>(dim)] += s.d;
    }
  }
  for (std::size_t m = 0; m < 3; ++m)
    for (std::size_t b = 0; b < 2; ++b) {
      auto& sp = g.split[m][b];
      if (sp.n_steady) sp.d_steady = d_steady[m][b] / sp.n_steady, sp.correct_steady = correct[m][b] / sp.n_steady;
      if (correct[m][b] > 0) sp.d_steady_correct = d_correct[m][b] / correct[m][b];
      if (sp.n_switch) sp.d_switch = d_switch[m][b] / sp.n_switch;
    }
  std::array<std::array<std::vector<int>, 2>, 3> switches;
  for (const auto& [key, gaze] : trial_gaze) {
    int n = 0, last = -1;
    for (const int x : gaze) {
      if (x < 0) continue;
      if (last >= 0 && x != last) ++n;
      last = x;
    }
    const auto m = static_cast<std::size_t>(method_index(std::get<1>(key)));
    switches[m][std::get<2>(key) == "multi" ? 1 : 0].push_back(n);
  }
  for (std::size_t m = 0; m < 3; ++m)
    for (std::size_t t = 0; t < 2; ++t) {
      g.n_trials[m][t] = static_cast<int>(switches[m][t].size());
      g.median_switches[m][t] = median(switches[m][t]);
    }
  return g;
}

void gaze_section(std::ostringstream& md, const GazeSummary& g) {
  if (!g.any) return;
  static const char* names[] = {"Proposed", "DAV", "DV"};
  md << "### Behind the numbers: where the subjects looked\n\n"
        "From the virtual subjects' gaze (steps.csv `gaze`: the stimulus looked at for most of each step's "
        "decoding window; `gaze_changes`: changes inside it). Switches: times per trial the gaze moved from one "
        "stimulus to another.\n\n"
        "| method | median switches per single-target trial | per multi-target trial |\n|---|---:|---:|\n";
  for (int m = 0; m < 3; ++m)
    md << "| " << names[m] << " | " << num(g.median_switches[m][0], 1) << " (" << g.n_trials[m][0] << " trials) | "
       << num(g.median_switches[m][1], 1) << " (" << g.n_trials[m][1] << " trials) |\n";
  md << "\nd of the decoded steps by the stimulus looked at and whether the window held a switch (a window "
        "with a switch mixes two responses, or a response and none):\n\n"
        "| method | looked at | steady windows | mean d | decoded as the gazed class | mean d of those | "
        "windows with a switch | mean d |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (int m = 0; m < 3; ++m)
    for (int b = 0; b < 2; ++b) {
      const auto& sp = g.split[static_cast<std::size_t>(m)][static_cast<std::size_t>(b)];
      if (!sp.n_steady && !sp.n_switch) continue;
      md << "| " << names[m] << " | " << (b ? "dim (180)" : "bright (255)") << " | " << sp.n_steady << " | "
         << num(sp.d_steady, 3) << " | " << (std::isnan(sp.correct_steady) ? "–" : num(100 * sp.correct_steady, 1) + " %")
         << " | " << num(sp.d_steady_correct, 3) << " | " << sp.n_switch << " | " << num(sp.d_switch, 3) << " |\n";
    }
  md << "\n";
}

}  // namespace reach::study
