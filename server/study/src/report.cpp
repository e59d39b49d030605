// report.md and the files of a report: the markdown writer (the agreement with the paper, the
// diagnostics' tables, Tables I–III, the ANOVA and pairwise tests, the figures' links), the CSVs,
// the figures as SVG and PNG, and the --json summary.
#include "reach/study/report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/gaze.hpp"
#include "reach/study/svg.hpp"
#include "report_common.hpp"

namespace reach::study {
namespace {

using report_impl::kMethodNames;
using report_impl::num;
using report_impl::pct;
using report_impl::pval;

// "proposed < dav < dv" by mean (ascending); NaN means last.
std::vector<int> rank_ascending(const std::vector<double>& mean) {
  std::vector<int> idx(mean.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) {
    const double x = std::isnan(mean[a]) ? std::numeric_limits<double>::infinity() : mean[a];
    const double y = std::isnan(mean[b]) ? std::numeric_limits<double>::infinity() : mean[b];
    return x < y;
  });
  return idx;
}
std::string ordering(const std::vector<double>& mean) {
  std::string s;
  for (int i : rank_ascending(mean)) s += (s.empty() ? "" : " < ") + std::string(kMethodNames[i]);
  return s;
}

// "Proposed 1.00, DAV 2.00, DV 3.00"
std::string triple(const std::vector<double>& m, int decimals = 2) {
  return std::string("Proposed ") + num(m[0], decimals) + ", DAV " + num(m[1], decimals) + ", DV " + num(m[2], decimals);
}

const PaperValue* paper(const std::string& key) {
  for (const auto& p : paper_values())
    if (key == p.key) return &p;
  return nullptr;
}

int decimals_of(const MetricResult& m) { return m.unit == "1" ? 4 : m.unit == "fraction" ? 3 : 2; }

void metric_table(std::ostringstream& md, const Analysis& a, const MetricResult& m) {
  const int dec = decimals_of(m);
  md << "| subject | Proposed | DAV | DV |\n|---|---:|---:|---:|\n";
  for (std::size_t i = 0; i < a.subjects.size(); ++i) {
    md << "| " << a.subjects[i];
    for (int j = 0; j < 3; ++j) md << " | " << num(m.values(static_cast<Eigen::Index>(i), j), dec);
    md << " |\n";
  }
  md << "| **mean ± SEM** |";
  for (int j = 0; j < 3; ++j) md << " **" << num(m.mean[j], dec) << "** ± " << num(m.sem[j], dec) << " |";
  md << "\n";
  if (const PaperValue* p = paper(m.key))
    md << "| paper (mean) | " << num(p->proposed, dec) << " | " << num(p->dav, dec) << " | " << num(p->dv, dec) << " |\n";
  md << "\n";
}


// What drives the speed of the proposed method: d and the speed of every decoded step, split by
// the cursor's distance to its target (far: > 120 px, where the subject is asked to look at the
// high-brightness stimuli; near: the low ones), beside v_cons.
void speed_diagnostics(std::ostringstream& md, const ReportInputs& in) {
  if (in.steps.empty() || in.subjects.empty()) return;
  std::map<std::string, double> v_cons;
  for (const auto& s : in.subjects) v_cons[s.subject] = s.v_cons_px_s;
  struct Acc {
    int n = 0, below = 0, d_pos = 0, d_neg = 0;
    double d = 0, speed = 0;
  };
  std::map<std::pair<int, int>, Acc> acc;  // (method, near?) → sums
  for (const auto& s : in.steps) {
    const auto it = v_cons.find(s.subject);
    if (s.cls < 0 || it == v_cons.end()) continue;
    const auto mit = std::find(methods().begin(), methods().end(), s.method);
    if (mit == methods().end()) continue;
    const bool near = std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) <= 120.0;
    Acc& a = acc[{static_cast<int>(mit - methods().begin()), near ? 1 : 0}];
    ++a.n;
    a.d += s.d;
    a.speed += s.speed_px_s;
    a.below += s.speed_px_s < it->second - 1e-9 ? 1 : 0;
    a.d_pos += s.d > 0.5 ? 1 : 0;
    a.d_neg += s.d < -0.5 ? 1 : 0;
  }
  double vc = 0;
  for (const auto& [k, v] : v_cons) vc += v / static_cast<double>(v_cons.size());
  md << "### Behind the numbers: d (eq. 7) and speed by distance to the target (all decoded steps)\n\n"
        "Mean v_cons over subjects: "
     << num(vc) << " px/s (v_m = 27). Far: cursor more than 120 px from its target (the subject looks at the "
        "high-brightness stimuli), near: within 120 px (the low ones).\n\n"
        "| method | where | steps | mean d | d > 0.5 | d < −0.5 | mean speed (px/s) | speed < v_cons |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& [key, a] : acc) {
    if (!a.n) continue;
    const double n = a.n;
    md << "| " << kMethodNames[key.first] << " | " << (key.second ? "near" : "far") << " | " << a.n << " | "
       << num(a.d / n, 3) << " | " << pct(a.d_pos / n) << " | " << pct(a.d_neg / n) << " | " << num(a.speed / n) << " | "
       << pct(a.below / n) << " |\n";
  }
  md << "\n";
}

void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw Error("study.io", "cannot write " + p.string());
}

}  // namespace

std::string report_markdown(const ReportInputs& in, const Analysis& a) {
  std::ostringstream md;
  md << "# " << in.title << "\n\n";
  if (!in.provenance.empty()) md << in.provenance << "\n\n";
  md << a.subjects.size() << " subjects, " << a.n_trials << " trials";
  if (a.n_aborted) md << " (" << a.n_aborted << " aborted, ignored)";
  md << ". Means over subjects; ± is the standard error of the mean over subjects. Statistics: one-way "
        "repeated-measures ANOVA across the three methods per metric (subjects with a value for all three); "
        "Mauchly's test of sphericity, and where it rejects (p < .05, or cannot be computed) the "
        "Greenhouse–Geisser corrected degrees of freedom and p are the reported ones; pairwise paired t-tests, "
        "two-sided, Holm step-down adjusted over the three pairs of each metric.\n\n";

  // ---- agreement with the paper
  md << "## Where the virtual cohort agrees with the paper, and where not\n\n";
  auto mean3 = [&](const char* key) { return a.metric(key).mean; };
  auto said = [&](bool ok) { return ok ? "**agrees**" : "**does not agree**"; };
  const std::vector<PaperCheck> checks = paper_checks(in, a);
  auto why = [&](const PaperCheck& c) {
    if (!c.agrees) md << "\n  - Why not: " << c.why << ".";
    md << "\n";
  };
  {
    const auto m = mean3("single_reaching_time_s");
    const auto& an = a.metric("single_reaching_time_s").anova;
    md << "- Single-target reaching time, paper Proposed < DAV < DV (23.37 < 27.75 < 29.72 s): ours " << ordering(m)
       << " (" << triple(m) << " s) — " << said(checks[0].agrees);
    if (an) md << "; ANOVA p = " << pval(an->p_reported());
    md << ".";
    why(checks[0]);
  }
  {
    const auto m = mean3("multi_reaching_time_s");
    const auto& an = a.metric("multi_reaching_time_s").anova;
    md << "- Multi-target reaching time, paper Proposed shortest (85.27 vs 107.70, 141.47 s): ours " << ordering(m)
       << " (" << triple(m) << " s) — " << said(checks[1].agrees);
    if (an) md << "; ANOVA p = " << pval(an->p_reported());
    md << ".";
    why(checks[1]);
  }
  {
    const auto m = mean3("single_last4_distance_px");
    const auto& an = a.metric("single_last4_distance_px").anova;
    md << "- Distance of the last 4 positions (single), paper Proposed smallest (15.87 vs 19.57, 18.70 px): ours "
       << ordering(m) << " (" << triple(m) << " px) — " << said(checks[2].agrees);
    if (an) md << "; ANOVA p = " << pval(an->p_reported());
    md << ".";
    why(checks[2]);
  }
  {
    const double d = a.metric("deceleration_success").mean[0];
    const double chance = deceleration_chance(in);
    md << "- Successful deceleration of the proposed method: paper 87.5 %, ours " << pct(d);
    if (std::isfinite(chance))
      md << "; chance (each subject's share of proposed steps below v_cons, to the 4th power, averaged) " << pct(chance);
    md << "; paper-like means well above chance (more than twice it) and above 50 %: " << said(checks[3].agrees) << ".";
    why(checks[3]);
  }
  {
    const auto m = mean3("single_reaching_time_s");
    const auto mm = mean3("multi_reaching_time_s");
    md << "- Magnitudes: single-target reaching times are " << num(m[0] / 23.37) << ", " << num(m[1] / 27.75) << ", "
       << num(m[2] / 29.72) << " × the paper's; multi-target " << num(mm[0] / 85.27) << ", " << num(mm[1] / 107.70)
       << ", " << num(mm[2] / 141.47) << " ×.\n";
  }
  if (!in.subjects.empty()) {
    double cca = 0, br = 0;
    for (const auto& s : in.subjects) cca += s.cca_accuracy, br += s.brightness_accuracy;
    cca /= static_cast<double>(in.subjects.size());
    br /= static_cast<double>(in.subjects.size());
    md << "- Offline accuracy: 4-class CCA " << pct(cca) << " (paper 90.5 %), brightness " << pct(br)
       << " (paper 69.1 %).\n";
  }
  {
    const auto t = mean3("tracking_error_norm");
    const auto tm = mean3("multi_tracking_error_norm");
    md << "- Tracking error / board diagonal (the paper gives no unit; its single 0.067 / 0.088 / 0.13 and multi "
          "0.23 / – / 0.39): ours single "
       << num(t[0], 4) << " / " << num(t[1], 4) << " / " << num(t[2], 4) << ", multi " << num(tm[0], 4) << " / "
       << num(tm[1], 4) << " / " << num(tm[2], 4) << " (" << ordering(t) << ").\n";
  }
  md << "\n";
  speed_diagnostics(md, in);
  gaze_section(md, summarise_gaze(in.steps));
  {
    const Diagnostics dg = diagnose(in);
    md << "### Behind the numbers: approach and hold (hit targets)\n\n"
          "Approach: from the target's appearance to the first step within the 30 px hit radius; hold: from "
          "there to the hit (4 consecutive steps inside).\n\n"
          "| method | task | targets | approach (s) | hold (s) |\n|---|---|---:|---:|---:|\n";
    for (int m = 0; m < 3; ++m)
      for (int t = 0; t < 2; ++t) {
        const PhaseTimes& p = dg.phases[m][t];
        if (!p.n_targets) continue;
        md << "| " << kMethodNames[m] << " | " << (t ? "multi" : "single") << " | " << p.n_targets << " | "
           << num(p.approach_s, 1) << " | " << num(p.hold_s, 1) << " |\n";
      }
    md << "\n";
  }

  // ---- paper vs ours
  md << "## The paper's numbers beside ours\n\n| metric | paper P / DAV / DV | ours P / DAV / DV | paper order | our order |\n"
        "|---|---|---|---|---|\n";
  for (const PaperValue& p : paper_values()) {
    const MetricResult& m = a.metric(p.key);
    const int dec = decimals_of(m);
    const std::vector<double> pv{p.proposed, p.dav, p.dv};
    md << "| " << m.label << " (" << m.unit << ") | " << num(p.proposed, dec) << " / " << num(p.dav, dec) << " / "
       << num(p.dv, dec) << " | " << num(m.mean[0], dec) << " / " << num(m.mean[1], dec) << " / " << num(m.mean[2], dec)
       << " | " << (std::isnan(p.dav) ? "–" : ordering(pv)) << " | " << ordering(m.mean) << " |\n";
  }
  md << "\n";

  // ---- calibration
  if (!in.subjects.empty()) {
    md << "## Calibration (offline, 4 blocks × 8 trials)\n\n| subject | method order | CCA acc. | brightness acc. | K | σ "
          "| v_cons (px/s) |\n|---|---|---:|---:|---:|---:|---:|\n";
    double cca = 0, br = 0;
    for (const auto& s : in.subjects) {
      md << "| " << s.subject << " | " << s.method_order << " | " << pct(s.cca_accuracy) << " | "
         << pct(s.brightness_accuracy) << " | " << s.n_components << " | " << num(s.sigma, 1) << " | "
         << num(s.v_cons_px_s) << " |\n";
      cca += s.cca_accuracy, br += s.brightness_accuracy;
    }
    const double n = static_cast<double>(in.subjects.size());
    md << "| **mean** | | **" << pct(cca / n) << "** | **" << pct(br / n) << "** | | | |\n| paper | | 90.5 % | 69.1 % | | | |\n\n";
  }

  // ---- tables
  struct T {
    const char* heading;
    const char* key;
  };
  const std::vector<T> tables = {
      {"Table I — single target: mean distance of the last 4 positions (px)", "single_last4_distance_px"},
      {"Table II — multi target: reaching time (s; a trial that missed a target counts as the 200 s limit)", "multi_reaching_time_s"},
      {"Table III — multi target: mean distance of the last 4 positions (px)", "multi_last4_distance_px"},
      {"Single target: reaching time (s, hits) — Fig. 10", "single_reaching_time_s"},
      {"Single target: final distance (px) — Fig. 10", "single_final_distance_px"},
      {"Successful deceleration (fraction of single-target hits) — Fig. 11a", "deceleration_success"},
      {"Failed single-target attempts (count) — Fig. 11b", "failures"},
      {"Arm tracking error, single target (mm) — Fig. 6", "tracking_error_mm"},
      {"Arm tracking error, single target (/ board diagonal)", "tracking_error_norm"},
      {"Arm tracking error, multi target (mm) — Fig. 12", "multi_tracking_error_mm"},
      {"Arm tracking error, multi target (/ board diagonal)", "multi_tracking_error_norm"},
  };
  md << "## Tables\n\n";
  for (const T& t : tables) {
    md << "### " << t.heading << "\n\n";
    metric_table(md, a, a.metric(t.key));
  }

  // ---- statistics
  md << "## Repeated-measures ANOVA (method: Proposed, DAV, DV)\n\n"
        "| metric | n | F(df1, df2) | p | Mauchly W (p) | GG ε | p (GG) | reported | partial η² |\n"
        "|---|---:|---|---:|---|---:|---:|---|---:|\n";
  for (const auto& m : a.metrics) {
    if (!m.anova) {
      md << "| " << m.key << " | " << m.n_complete << " | – | – | – | – | – | too few complete subjects | – |\n";
      continue;
    }
    const RmAnova& r = *m.anova;
    md << "| " << m.key << " | " << r.n << " | F(" << num(r.df1, 0) << ", " << num(r.df2, 0) << ") = " << num(r.F)
       << " | " << pval(r.p) << " | " << num(r.mauchly_w, 3) << " (" << pval(r.mauchly_p) << ") | "
       << num(r.gg_epsilon, 3) << " | " << pval(r.p_gg) << " | "
       << (r.gg_applied ? "GG: F(" + num(r.df1_reported()) + ", " + num(r.df2_reported()) + "), p " + pval(r.p_reported())
                        : "uncorrected, p " + pval(r.p))
       << " " << stars(r.p_reported()) << " | " << num(r.partial_eta2, 3) << " |\n";
  }
  md << "\nDeceleration success is 0 for DAV and DV by construction (their speed is v_cons); its ANOVA is shown "
        "for completeness only.\n\n";
  md << "### Pairwise paired t-tests (two-sided, Holm-adjusted within each metric)\n\n"
        "| metric | pair | mean difference | t(df) | p | p (Holm) | |\n|---|---|---:|---|---:|---:|---|\n";
  for (const auto& m : a.metrics)
    for (const PairedT& t : m.pairwise)
      md << "| " << m.key << " | " << kMethodNames[t.a] << " − " << kMethodNames[t.b] << " | "
         << num(t.mean_diff, decimals_of(m)) << " | t(" << num(t.df, 0) << ") = " << num(t.t) << " | " << pval(t.p)
         << " | " << pval(t.p_holm) << " | " << stars(t.p_holm) << " |\n";
  md << "\n";

  // ---- figures
  md << "## Figures\n\n";
  for (const auto& [name, canvas] : report_impl::figure_canvases(in, a))
    md << "![" << name << "](figures/" << name << ".png) ([SVG](figures/" << name << ".svg))\n\n";
  return md.str();
}


void write_report(const std::string& dir, const ReportInputs& in, const Analysis& a) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "figures", ec);
  if (ec) throw Error("study.io", "cannot create " + dir + "/figures: " + ec.message());
  write_file(fs::path(dir) / "report.md", report_markdown(in, a));
  {
    std::ostringstream s;
    write_trials_csv(s, in.trials);
    write_file(fs::path(dir) / "trials.csv", s.str());
  }
  {
    std::ostringstream s;
    write_steps_csv(s, in.steps);
    write_file(fs::path(dir) / "steps.csv", s.str());
  }
  {
    std::ostringstream s;
    write_subjects_csv(s, in.subjects);
    write_file(fs::path(dir) / "subjects.csv", s.str());
  }
  for (const auto& [name, canvas] : report_impl::figure_canvases(in, a)) {
    write_file(fs::path(dir) / "figures" / (name + ".svg"), canvas.str());
    svg::write_png(canvas, (fs::path(dir) / "figures" / (name + ".png")).string());
  }
}

nlohmann::json summary_json(const Analysis& a, double wall_s) {
  static const char* keys[] = {"single_reaching_time_s", "single_final_distance_px", "single_last4_distance_px",
                               "multi_reaching_time_s",  "multi_last4_distance_px",  "deceleration_success",
                               "failures",               "tracking_error_mm"};
  auto jnum = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j;
  j["methods"] = nlohmann::json::object();
  for (int m = 0; m < 3; ++m) {
    nlohmann::json o = nlohmann::json::object();
    for (const char* k : keys) o[k] = jnum(a.metric(k).mean[m]);
    j["methods"][methods()[m]] = o;
  }
  j["anova"] = nlohmann::json::object();
  for (const char* k : keys) {
    const auto& an = a.metric(k).anova;
    j["anova"][k] = an ? nlohmann::json{{"F", jnum(an->F)}, {"p", jnum(an->p_reported())}}
                       : nlohmann::json{{"F", nullptr}, {"p", nullptr}};
  }
  j["wall_s"] = wall_s;
  return j;
}

}  // namespace reach::study
