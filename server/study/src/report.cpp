#include "reach/study/report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/gaze.hpp"
#include "reach/study/svg.hpp"

namespace reach::study {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
using svg::fmt;

const char* kMethodNames[] = {"Proposed", "DAV", "DV"};

std::string num(double v, int decimals = 2) { return std::isnan(v) ? "–" : fmt(v, decimals); }
std::string pct(double v) { return std::isnan(v) ? "–" : fmt(100 * v, 1) + " %"; }
std::string pval(double p) {
  if (std::isnan(p)) return "–";
  if (p < 0.001) return "< .001";
  std::string s = fmt(p, 3);
  return s[0] == '0' ? s.substr(1) : s;  // APA style: no leading zero
}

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

// Median-free summaries of the step table per subject/method/task/trial/attempt.
using StepKey = std::tuple<std::string, std::string, std::string, int, int>;
std::map<StepKey, std::vector<const StepRow*>> group_steps(const std::vector<StepRow>& steps) {
  std::map<StepKey, std::vector<const StepRow*>> g;
  for (const auto& s : steps) g[{s.subject, s.method, s.task, s.trial_index, s.attempt}].push_back(&s);
  return g;
}

// The trial the trajectory figures show: the first subject's first single-target trial, its
// final attempt for each method.
struct Shown {
  std::string subject;
  int trial = 0;
  std::vector<std::vector<const StepRow*>> per_method;  // (3)
};
std::optional<Shown> shown_trial(const ReportInputs& in) {
  if (in.steps.empty()) return std::nullopt;
  const auto g = group_steps(in.steps);
  Shown s;
  s.subject = in.steps.front().subject;
  s.per_method.resize(3);
  for (int j = 0; j < 3; ++j) {
    int best_attempt = -1;
    for (const auto& [key, rows] : g) {
      const auto& [subj, method, task, trial, attempt] = key;
      if (subj == s.subject && method == methods()[j] && task == "single" && trial == s.trial && attempt > best_attempt) {
        best_attempt = attempt;
        s.per_method[j] = rows;
      }
    }
  }
  return s;
}

double column_max(const MetricResult& m) {
  double hi = 0;
  for (int j = 0; j < 3; ++j)
    if (std::isfinite(m.mean[j])) hi = std::max(hi, m.mean[j] + (std::isfinite(m.sem[j]) ? m.sem[j] : 0));
  return hi;
}

void legend(svg::Canvas& c, double x, double y) {
  for (int j = 0; j < 3; ++j) {
    c.line(x + j * 90, y, x + j * 90 + 18, y, svg::method_colour(j), 3);
    c.text(x + j * 90 + 22, y + 4, kMethodNames[j], 11, "start");
  }
}

svg::Canvas fig5a(const ReportInputs& in) {
  svg::Canvas c(520, 420);
  const Eigen::MatrixXd& h = in.features_high;
  const Eigen::MatrixXd& l = in.features_low;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Eigen::MatrixXd* m : {&h, &l})
    for (Eigen::Index i = 0; i < m->rows(); ++i) {
      x0 = std::min(x0, (*m)(i, 0)), x1 = std::max(x1, (*m)(i, 0));
      y0 = std::min(y0, (*m)(i, 1)), y1 = std::max(y1, (*m)(i, 1));
    }
  const double mx = (x1 - x0) * 0.05 + 1e-9, my = (y1 - y0) * 0.05 + 1e-9;
  svg::Axes ax{70, 40, 420, 320, x0 - mx, x1 + mx, y0 - my, y1 + my};
  ax.draw(c, "CCA coefficient rho", "PSD alpha", "Fig. 5a  calibration features, " + in.features_subject);
  for (Eigen::Index i = 0; i < l.rows(); ++i) c.circle(ax.px(l(i, 0)), ax.py(l(i, 1)), 2.5, "#1f77b4", "none", 0.6);
  for (Eigen::Index i = 0; i < h.rows(); ++i) c.circle(ax.px(h(i, 0)), ax.py(h(i, 1)), 2.5, "#d62728", "none", 0.6);
  c.circle(90, 56, 4, "#d62728");
  c.text(98, 60, "high brightness (" + std::to_string(h.rows()) + ")", 11, "start");
  c.circle(90, 72, 4, "#1f77b4");
  c.text(98, 76, "low brightness (" + std::to_string(l.rows()) + ")", 11, "start");
  return c;
}

svg::Canvas fig5b(const ReportInputs& in) {
  const auto& s = in.subjects;
  const double bw = 520.0 / std::max<std::size_t>(1, s.size());
  svg::Canvas c(640, 380);
  svg::Axes ax{70, 40, 540, 270, 0, static_cast<double>(s.size()), 0, 100};
  ax.draw(c, "", "accuracy (%)", "Fig. 5b  brightness (red) and 4-class CCA (grey) accuracy per subject", 5, false);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double x = ax.px(static_cast<double>(i));
    c.rect(x + bw * 0.15, ax.py(100 * s[i].cca_accuracy), bw * 0.3, ax.py(0) - ax.py(100 * s[i].cca_accuracy), "#aaaaaa");
    c.rect(x + bw * 0.5, ax.py(100 * s[i].brightness_accuracy), bw * 0.3,
           ax.py(0) - ax.py(100 * s[i].brightness_accuracy), "#d62728");
    c.text(x + bw / 2, ax.py(0) + 16, s[i].subject, 10);
  }
  c.line(ax.px(0), ax.py(69.1), ax.px(static_cast<double>(s.size())), ax.py(69.1), "#d62728", 1, "5,3");
  c.line(ax.px(0), ax.py(90.5), ax.px(static_cast<double>(s.size())), ax.py(90.5), "#666", 1, "5,3");
  c.text(ax.px(0) + 4, ax.py(69.1) - 4, "paper brightness 69.1 %", 10, "start", 0, "#d62728");
  c.text(ax.px(0) + 4, ax.py(90.5) - 4, "paper CCA 90.5 %", 10, "start", 0, "#666");
  c.line(ax.px(0), ax.py(50), ax.px(static_cast<double>(s.size())), ax.py(50), "#000", 0.8, "2,2");
  c.text(ax.px(static_cast<double>(s.size())) - 4, ax.py(50) - 4, "brightness chance 50 %", 10, "end");
  return c;
}

svg::Canvas fig7(const Shown& sh) {
  svg::Canvas c(980, 420);
  svg::Axes scr{60, 50, 530, 310, 0, 1060, 0, 620, true};
  scr.draw(c, "x (px)", "y (px)", "Fig. 7a  cursor, " + sh.subject + " single-target trial " + std::to_string(sh.trial + 1));
  // Robot board: horizontal = robot y (mm), vertical = robot x (mm); extents from the data.
  double ry0 = 1e300, ry1 = -1e300, rx0 = 1e300, rx1 = -1e300;
  for (const auto& rows : sh.per_method)
    for (const StepRow* s : rows)
      for (const auto& [x, y] : {std::pair{s->tcp_x_mm, s->tcp_y_mm}, std::pair{s->projected_x_mm, s->projected_y_mm}}) {
        rx0 = std::min(rx0, x), rx1 = std::max(rx1, x), ry0 = std::min(ry0, y), ry1 = std::max(ry1, y);
      }
  // Equal scale on both axes (mm per px), centred on the data.
  const double pad = 10, mm_per_px = std::max((ry1 - ry0 + 2 * pad) / 270, (rx1 - rx0 + 2 * pad) / 310);
  const double cy = (ry0 + ry1) / 2, cx = (rx0 + rx1) / 2;
  // Robot y grows to the left and robot x upwards: eq. 12 negates both, so the arm's path looks
  // like the cursor's.
  svg::Axes rob{680, 50, 270, 310, cy + 135 * mm_per_px, cy - 135 * mm_per_px, cx - 155 * mm_per_px, cx + 155 * mm_per_px};
  rob.draw(c, "robot y (mm)", "robot x (mm)", "Fig. 7b  arm TCP (solid), cursor on board (dashed)", 4);
  bool target_drawn = false;
  for (int j = 0; j < 3; ++j) {
    const auto& rows = sh.per_method[j];
    if (rows.empty()) continue;
    if (!target_drawn) {
      const StepRow* t = rows.front();
      c.circle(scr.px(t->target_x_px), scr.py(t->target_y_px), 25 * scr.width / 1060, "#ff0000", "none", 0.35);
      c.circle(scr.px(530), scr.py(310), 4, "#000");
      target_drawn = true;
    }
    std::vector<double> xs{scr.px(530)}, ys{scr.py(310)}, ax, ay, bx, by;
    for (const StepRow* s : rows) {
      xs.push_back(scr.px(s->cursor_x_px));
      ys.push_back(scr.py(s->cursor_y_px));
      ax.push_back(rob.px(s->tcp_y_mm));
      ay.push_back(rob.py(s->tcp_x_mm));
      bx.push_back(rob.px(s->projected_y_mm));
      by.push_back(rob.py(s->projected_x_mm));
    }
    c.polyline(xs, ys, svg::method_colour(j), 2);
    c.polyline(ax, ay, svg::method_colour(j), 2);
    c.polyline(bx, by, svg::method_colour(j), 1, "4,3");
  }
  legend(c, 60, 405);
  return c;
}

svg::Canvas fig8(const Shown& sh, double v_cons) {
  svg::Canvas c(980, 400);
  double t_max = 1, v_max = 40;
  for (const auto& rows : sh.per_method)
    for (const StepRow* s : rows) {
      t_max = std::max(t_max, s->t_s);
      v_max = std::max({v_max, std::fabs(s->vx_px_s), std::fabs(s->vy_px_s), s->speed_px_s});
    }
  t_max = svg::nice_ceiling(t_max);
  v_max = svg::nice_ceiling(v_max);
  svg::Axes sp{60, 50, 400, 280, 0, t_max, 0, v_max};
  sp.draw(c, "trial time (s)", "speed (px/s)", "Fig. 8a  speed of the velocity law");
  svg::Axes ve{550, 50, 400, 280, 0, t_max, -v_max * 1.5, v_max * 1.5};
  ve.draw(c, "trial time (s)", "velocity (px/s)", "Fig. 8b  cursor velocity x (solid), y (dashed)");
  if (std::isfinite(v_cons)) {
    c.line(sp.px(0), sp.py(v_cons), sp.px(t_max), sp.py(v_cons), "#000", 0.8, "2,2");
    c.text(sp.px(t_max) - 4, sp.py(v_cons) - 4, "v_cons " + fmt(v_cons, 1), 10, "end");
  }
  for (int j = 0; j < 3; ++j) {
    std::vector<double> t, v, tx, vx, vy;
    for (const StepRow* s : sh.per_method[j]) {
      t.push_back(sp.px(s->t_s));
      v.push_back(sp.py(s->speed_px_s));
      tx.push_back(ve.px(s->t_s));
      vx.push_back(ve.py(s->vx_px_s));
      vy.push_back(ve.py(s->vy_px_s));
    }
    c.polyline(t, v, svg::method_colour(j), 1.5);
    c.polyline(tx, vx, svg::method_colour(j), 1.5);
    c.polyline(tx, vy, svg::method_colour(j), 1.2, "4,3");
  }
  legend(c, 60, 385);
  return c;
}

void bar_panel(svg::Canvas& c, double left, double top, const MetricResult& m, const std::string& title) {
  const double hi0 = column_max(m);
  const double scale = m.unit == "fraction" ? 100.0 : 1.0;
  double hi = svg::nice_ceiling(hi0 * scale * 1.45);
  svg::Axes ax{left, top, 200, 190, 0, 3, 0, hi};
  ax.draw(c, "", m.unit == "fraction" ? "%" : m.unit, title, 4, false);
  for (int j = 0; j < 3; ++j) {
    const double mu = m.mean[j] * scale, se = m.sem[j] * scale;
    const double x = ax.px(j + 0.5);
    if (std::isfinite(mu)) c.rect(x - 25, ax.py(mu), 50, ax.py(0) - ax.py(mu), svg::method_colour(j));
    if (std::isfinite(mu) && std::isfinite(se)) {
      c.line(x, ax.py(mu - se), x, ax.py(mu + se), "#000", 1.2);
      c.line(x - 8, ax.py(mu + se), x + 8, ax.py(mu + se), "#000", 1.2);
      c.line(x - 8, ax.py(mu - se), x + 8, ax.py(mu - se), "#000", 1.2);
    }
    c.text(x, ax.py(0) + 15, kMethodNames[j], 10);
  }
  // Significance brackets of the Holm-adjusted pairwise tests, stacked above the bars.
  double y = ax.py(hi0 * scale) - 10;  // px; each bracket 16 px above the previous
  for (const PairedT& t : m.pairwise) {
    const std::string s = stars(t.p_holm);
    if (s == "n.s." || s == "n/a") continue;
    const double xa = ax.px(t.a + 0.5), xb = ax.px(t.b + 0.5);
    c.line(xa, y, xb, y, "#000", 1);
    c.line(xa, y, xa, y + 5, "#000", 1);
    c.line(xb, y, xb, y + 5, "#000", 1);
    c.text((xa + xb) / 2, y - 2, s, 12);
    y -= 16;
  }
}

svg::Canvas fig10(const Analysis& a) {
  const std::vector<std::pair<std::string, std::string>> panels = {
      {"single_reaching_time_s", "single: reaching time"},   {"single_final_distance_px", "single: final distance"},
      {"single_last4_distance_px", "single: last-4 distance"}, {"multi_reaching_time_s", "multi: reaching time"},
      {"multi_last4_distance_px", "multi: last-4 distance"},   {"tracking_error_mm", "single: tracking error"}};
  svg::Canvas c(900, 580);
  c.text(450, 18, "Fig. 10  means over subjects, SEM error bars, Holm-adjusted paired t-tests (* .05, ** .01, *** .001)", 12);
  for (std::size_t i = 0; i < panels.size(); ++i)
    bar_panel(c, 70 + 290.0 * static_cast<double>(i % 3), 60 + 270.0 * static_cast<double>(i / 3), a.metric(panels[i].first),
              panels[i].second);
  return c;
}

svg::Canvas fig11(const Analysis& a) {
  svg::Canvas c(900, 340);
  const MetricResult& dec = a.metric("deceleration_success");
  const MetricResult& fail = a.metric("failures");
  const double n = static_cast<double>(a.subjects.size());
  svg::Axes ax{60, 40, 360, 230, 0, n, 0, 100};
  ax.draw(c, "", "successful deceleration (%)", "Fig. 11a  proposed method, per subject", 5, false);
  const double bw = 360 / std::max(1.0, n);
  for (std::size_t i = 0; i < a.subjects.size(); ++i) {
    const double v = 100 * dec.values(static_cast<Eigen::Index>(i), 0);
    const double x = ax.px(static_cast<double>(i));
    if (std::isfinite(v)) c.rect(x + bw * 0.2, ax.py(v), bw * 0.6, ax.py(0) - ax.py(v), svg::method_colour(0));
    c.text(x + bw / 2, ax.py(0) + 14, a.subjects[i], 9);
  }
  c.line(ax.px(0), ax.py(87.5), ax.px(n), ax.py(87.5), "#000", 1, "5,3");
  c.text(ax.px(n) - 4, ax.py(87.5) - 4, "paper 87.5 %", 10, "end");
  double fmax = 1;
  for (Eigen::Index i = 0; i < fail.values.rows(); ++i)
    for (int j = 0; j < 3; ++j)
      if (std::isfinite(fail.values(i, j))) fmax = std::max(fmax, fail.values(i, j));
  svg::Axes bx{500, 40, 360, 230, 0, n, 0, svg::nice_ceiling(fmax)};
  bx.draw(c, "", "failed attempts", "Fig. 11b  failures per subject and method", 4, false);
  for (std::size_t i = 0; i < a.subjects.size(); ++i) {
    const double x = bx.px(static_cast<double>(i));
    for (int j = 0; j < 3; ++j) {
      const double v = fail.values(static_cast<Eigen::Index>(i), j);
      if (std::isfinite(v)) c.rect(x + bw * (0.1 + 0.27 * j), bx.py(v), bw * 0.25, bx.py(0) - bx.py(v), svg::method_colour(j));
    }
    c.text(x + bw / 2, bx.py(0) + 14, a.subjects[i], 9);
  }
  legend(c, 500, 325);
  return c;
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

const std::vector<PaperValue>& paper_values() {
  static const std::vector<PaperValue> v = {
      {"single_reaching_time_s", 23.37, 27.75, 29.72},
      {"multi_reaching_time_s", 85.27, 107.70, 141.47},
      {"single_last4_distance_px", 15.87, 19.57, 18.70},
      {"deceleration_success", 0.875, kNaN, kNaN},
  };
  return v;
}

double deceleration_chance(const ReportInputs& in) {
  if (in.steps.empty() || in.subjects.empty()) return kNaN;
  std::map<std::string, double> v_cons;
  for (const auto& s : in.subjects) v_cons[s.subject] = s.v_cons_px_s;
  std::map<std::string, std::pair<int, int>> below;  // subject → (below, all)
  for (const auto& s : in.steps) {
    if (s.method != "proposed" || s.task != "single" || s.cls < 0) continue;
    const auto it = v_cons.find(s.subject);
    if (it == v_cons.end()) continue;
    auto& b = below[s.subject];
    b.first += s.speed_px_s < it->second ? 1 : 0;
    ++b.second;
  }
  if (below.empty()) return kNaN;
  double sum = 0;
  for (const auto& [subj, b] : below) sum += std::pow(static_cast<double>(b.first) / b.second, 4);
  return sum / static_cast<double>(below.size());
}

Diagnostics diagnose(const ReportInputs& in) {
  Diagnostics dg{};
  dg.mean_v_cons_px_s = dg.proposed_far_speed_px_s = dg.proposed_far_confident_high = kNaN;
  dg.proposed_near_below_v_cons = dg.mean_brightness_accuracy = kNaN;
  std::map<std::string, double> v_cons;
  if (!in.subjects.empty()) {
    double vc = 0, br = 0;
    for (const auto& s : in.subjects) {
      v_cons[s.subject] = s.v_cons_px_s;
      vc += s.v_cons_px_s;
      br += s.brightness_accuracy;
    }
    dg.mean_v_cons_px_s = vc / static_cast<double>(in.subjects.size());
    dg.mean_brightness_accuracy = br / static_cast<double>(in.subjects.size());
  }
  auto method_of = [](const std::string& m) {
    const auto it = std::find(methods().begin(), methods().end(), m);
    return it == methods().end() ? -1 : static_cast<int>(it - methods().begin());
  };
  // The proposed method's speed far from and near the target.
  int n_far = 0, n_far_high = 0, n_near = 0, n_near_below = 0;
  double far_speed = 0;
  for (const auto& s : in.steps) {
    const auto it = v_cons.find(s.subject);
    if (s.method != "proposed" || s.cls < 0 || it == v_cons.end()) continue;
    if (std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) > 120.0) {
      ++n_far;
      far_speed += s.speed_px_s;
      n_far_high += s.d > 0.5 ? 1 : 0;
    } else {
      ++n_near;
      n_near_below += s.speed_px_s < it->second - 1e-9 ? 1 : 0;
    }
  }
  if (n_far) {
    dg.proposed_far_speed_px_s = far_speed / n_far;
    dg.proposed_far_confident_high = static_cast<double>(n_far_high) / n_far;
  }
  if (n_near) dg.proposed_near_below_v_cons = static_cast<double>(n_near_below) / n_near;
  // Approach and hold of every hit target: steps of one attempt, split where the target moves.
  std::map<std::tuple<std::string, std::string, std::string, int, int>, std::string> status;
  for (const auto& t : in.trials) status[{t.subject, t.method, t.task, t.trial_index, t.attempt}] = t.status;
  double sum[3][2][2] = {};
  auto close_segment = [&](int m, int task, double t_start, double t_entry, double t_end) {
    if (m < 0 || std::isnan(t_entry)) return;
    sum[m][task][0] += t_entry - t_start;
    sum[m][task][1] += t_end - t_entry;
    ++dg.phases[m][task].n_targets;
  };
  for (std::size_t i = 0; i < in.steps.size();) {
    const StepRow& first = in.steps[i];
    std::size_t j = i;
    while (j < in.steps.size() && in.steps[j].subject == first.subject && in.steps[j].method == first.method &&
           in.steps[j].task == first.task && in.steps[j].trial_index == first.trial_index &&
           in.steps[j].attempt == first.attempt)
      ++j;
    const int m = method_of(first.method), task = first.task == "multi" ? 1 : 0;
    const auto st = status.find({first.subject, first.method, first.task, first.trial_index, first.attempt});
    const bool trial_hit = st != status.end() && st->second == "hit";
    double t_start = 0, t_entry = kNaN;
    for (std::size_t k = i; k < j; ++k) {
      const StepRow& s = in.steps[k];
      if (std::isnan(t_entry) && std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) < 30.0)
        t_entry = s.t_s;
      const bool last = k + 1 == j;
      const bool target_moves = !last && (in.steps[k + 1].target_x_px != s.target_x_px || in.steps[k + 1].target_y_px != s.target_y_px);
      if (target_moves || (last && trial_hit)) {
        close_segment(m, task, t_start, t_entry, s.t_s);
        t_start = s.t_s;
        t_entry = kNaN;
      }
    }
    i = j;
  }
  for (int m = 0; m < 3; ++m)
    for (int t = 0; t < 2; ++t)
      if (const int n = dg.phases[m][t].n_targets) {
        dg.phases[m][t].approach_s = sum[m][t][0] / n;
        dg.phases[m][t].hold_s = sum[m][t][1] / n;
      }
  return dg;
}

std::vector<PaperCheck> paper_checks(const ReportInputs& in, const Analysis& a) {
  const Diagnostics dg = diagnose(in);
  auto mean3 = [&](const char* key) { return a.metric(key).mean; };
  // Reasons a reaching-time ordering can fail, each stated only when the numbers show it.
  auto time_reasons = [&](int task, const std::vector<double>& m) {
    std::string why;
    const auto& P = dg.phases[0][task];
    const auto& A = dg.phases[1][task];
    const auto& D = dg.phases[2][task];
    if (!(m[0] < m[1] && m[0] < m[2]) && std::isfinite(dg.proposed_far_speed_px_s) &&
        std::isfinite(dg.mean_v_cons_px_s) && !(dg.proposed_far_speed_px_s > dg.mean_v_cons_px_s + 0.5))
      why += "the proposed method is not faster far from the target (its mean speed beyond 120 px is " +
             num(dg.proposed_far_speed_px_s) + " px/s against a mean v_cons of " + num(dg.mean_v_cons_px_s) +
             "; d > 0.5 in " + pct(dg.proposed_far_confident_high) +
             " of those steps, and eq. 9 is flat around σ, so only d near 1 gives speed); ";
    if (A.approach_s < D.approach_s && A.hold_s > D.hold_s)
      why += "the attenuation of eq. 11 brings DAV to the hit radius sooner than DV (" + num(A.approach_s, 1) + " vs " +
             num(D.approach_s, 1) + " s) but makes it slower to stay there for 4 steps (" + num(A.hold_s, 1) + " vs " +
             num(D.hold_s, 1) + " s: carried velocities add up when classes alternate near the target; the proposed "
             "method " + num(P.approach_s, 1) + " and " + num(P.hold_s, 1) + " s); ";
    if (why.empty()) why = "no cause found in the speed or phase diagnostics; ";
    return why.substr(0, why.size() - 2);
  };
  // The pairs of the paper's ordering that ours reverses, each with its paired test: a reversal
  // the subjects cannot tell apart (Holm p ≥ .05) is sampling noise, which is a reason too.
  auto reversed_pairs = [&](const char* key, std::vector<std::pair<int, int>> paper_lt, const char* unit) {
    const MetricResult& mr = a.metric(key);
    std::string why;
    for (const auto& [i, j] : paper_lt) {
      if (mr.mean[static_cast<std::size_t>(i)] < mr.mean[static_cast<std::size_t>(j)]) continue;
      const PairedT* t = nullptr;
      for (const auto& pt : mr.pairwise)
        if ((pt.a == i && pt.b == j) || (pt.a == j && pt.b == i)) t = &pt;
      why += std::string(kMethodNames[i]) + " − " + kMethodNames[j] + " = " +
             num(mr.mean[static_cast<std::size_t>(i)] - mr.mean[static_cast<std::size_t>(j)]) + " " + unit;
      if (t && std::isfinite(t->p_holm) && t->p_holm >= 0.05)
        why += ", which the " + std::to_string(t->n) + " subjects cannot tell from no difference (paired t, Holm p = " +
               pval(t->p_holm) + ")";
      else if (t && std::isfinite(t->p_holm))
        why += " (paired t, Holm p = " + pval(t->p_holm) + ": a real difference)";
      why += "; ";
    }
    return why;
  };
  auto indistinguishable = [](const std::string& why) { return why.find("cannot tell") != std::string::npos; };
  auto trim = [](std::string why) {
    if (why.size() >= 2 && why.compare(why.size() - 2, 2, "; ") == 0) why.resize(why.size() - 2);
    return why;
  };
  // The paper's ordering of a reaching time: every (i, j) of paper_lt has mean i < mean j.
  auto reaching_check = [&](const char* key, int task, const std::vector<std::pair<int, int>>& paper_lt) {
    const auto m = mean3(key);
    PaperCheck c{key, true, ""};
    for (const auto& [i, j] : paper_lt) c.agrees = c.agrees && m[static_cast<std::size_t>(i)] < m[static_cast<std::size_t>(j)];
    if (c.agrees) return c;
    const std::string pairs = reversed_pairs(key, paper_lt, "s");
    std::string reasons = time_reasons(task, m);
    if (indistinguishable(pairs) && reasons.rfind("no cause found", 0) == 0) reasons.clear();
    c.why = trim(pairs + reasons);
    return c;
  };
  std::vector<PaperCheck> out;
  out.push_back(reaching_check("single_reaching_time_s", 0, {{0, 1}, {1, 2}}));
  out.push_back(reaching_check("multi_reaching_time_s", 1, {{0, 1}, {0, 2}}));
  {
    const auto m = mean3("single_last4_distance_px");
    PaperCheck c{"single_last4_distance_px", m[0] < m[1] && m[0] < m[2], ""};
    if (!c.agrees) {
      c.why = reversed_pairs("single_last4_distance_px", {{0, 1}, {0, 2}}, "px");
      if (std::isfinite(dg.proposed_near_below_v_cons))
        c.why += "near the target (within 120 px) " + pct(dg.proposed_near_below_v_cons) +
                 " of the proposed method's steps are slower than v_cons";
      else if (!indistinguishable(c.why))
        c.why = "no cause found: without the subjects' models (v_cons) the steps cannot be compared with v_cons";
      c.why = trim(c.why);
    }
    out.push_back(c);
  }
  {
    const double d = a.metric("deceleration_success").mean[0];
    const double chance = deceleration_chance(in);
    PaperCheck c{"deceleration_success", d > 2 * chance && d > 0.5, ""};
    if (!c.agrees && !std::isfinite(dg.proposed_near_below_v_cons)) {
      c.why = "no cause found: without the subjects' models (v_cons) the steps cannot be compared with v_cons";
    } else if (!c.agrees) {
      const double p = dg.proposed_near_below_v_cons;
      c.why = "within 120 px of the target a proposed step is below v_cons with probability " + num(p, 2) +
              " (four independent steps: " + pct(std::pow(p, 4)) + "); that needs d below d_m, and at a brightness "
              "accuracy of " + pct(dg.mean_brightness_accuracy) + " (paper 69.1 %) the dim stimulus's d crosses d_m often";
    }
    out.push_back(c);
  }
  return out;
}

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
  for (const auto& [name, body] : figures(in, a))
    md << "![" << name << "](figures/" << name << ".png) ([SVG](figures/" << name << ".svg))\n\n";
  return md.str();
}

namespace {
std::vector<std::pair<std::string, svg::Canvas>> figure_canvases(const ReportInputs& in, const Analysis& a) {
  std::vector<std::pair<std::string, svg::Canvas>> out;
  if (in.features_high.rows() + in.features_low.rows() > 0) out.emplace_back("fig5a_features", fig5a(in));
  if (!in.subjects.empty()) out.emplace_back("fig5b_accuracy", fig5b(in));
  if (const auto sh = shown_trial(in)) {
    double v_cons = kNaN;
    for (const auto& s : in.subjects)
      if (s.subject == sh->subject) v_cons = s.v_cons_px_s;
    out.emplace_back("fig7_trajectories", fig7(*sh));
    out.emplace_back("fig8_speed_velocity", fig8(*sh, v_cons));
  }
  out.emplace_back("fig10_metrics", fig10(a));
  out.emplace_back("fig11_deceleration_failures", fig11(a));
  return out;
}
}  // namespace

std::vector<std::pair<std::string, std::string>> figures(const ReportInputs& in, const Analysis& a) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [name, canvas] : figure_canvases(in, a)) out.emplace_back(name, canvas.str());
  return out;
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
  for (const auto& [name, canvas] : figure_canvases(in, a)) {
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
