// The report's figures (Fig. 5a, 5b, 7, 8, 10, 11) from its tables: which trial the trajectory
// figures show, the canvases, and figures() that gives them as SVG documents.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "report_common.hpp"
#include "reach/study/report.hpp"
#include "reach/study/svg.hpp"

namespace reach::study {
namespace report_impl {
namespace {

using svg::fmt;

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
  ax.draw(c, "CCA coefficient ρ", "PSD α", "Fig. 5a  calibration features, " + in.features_subject);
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

// The pixel path of one pair of a step's columns, every step of a trial, under axes a.
struct Path {
  std::vector<double> x, y;
};
Path path(const std::vector<const StepRow*>& rows, const svg::Axes& a, double core::Step::*x, double core::Step::*y) {
  Path p;
  for (const StepRow* s : rows) {
    p.x.push_back(a.px(s->*x));
    p.y.push_back(a.py(s->*y));
  }
  return p;
}

void draw(svg::Canvas& c, const Path& p, const std::string& colour, double width, const std::string& dash = "") {
  c.polyline(p.x, p.y, colour, width, dash);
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
    Path cursor = path(rows, scr, &core::Step::cursor_x_px, &core::Step::cursor_y_px);
    cursor.x.insert(cursor.x.begin(), scr.px(530));  // from the centre, where every trial starts
    cursor.y.insert(cursor.y.begin(), scr.py(310));
    draw(c, cursor, svg::method_colour(j), 2);
    draw(c, path(rows, rob, &core::Step::tcp_y_mm, &core::Step::tcp_x_mm), svg::method_colour(j), 2);
    draw(c, path(rows, rob, &core::Step::projected_y_mm, &core::Step::projected_x_mm), svg::method_colour(j), 1, "4,3");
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
    c.text(sp.px(t_max) - 4, sp.py(v_cons) - 4, "v_{cons} " + fmt(v_cons, 1), 10, "end");
  }
  for (int j = 0; j < 3; ++j) {
    const auto& rows = sh.per_method[j];
    draw(c, path(rows, sp, &core::Step::t_s, &core::Step::speed_px_s), svg::method_colour(j), 1.5);
    draw(c, path(rows, ve, &core::Step::t_s, &core::Step::vx_px_s), svg::method_colour(j), 1.5);
    draw(c, path(rows, ve, &core::Step::t_s, &core::Step::vy_px_s), svg::method_colour(j), 1.2, "4,3");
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

}  // namespace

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

}  // namespace report_impl

std::vector<std::pair<std::string, std::string>> figures(const ReportInputs& in, const Analysis& a) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [name, canvas] : report_impl::figure_canvases(in, a)) out.emplace_back(name, canvas.str());
  return out;
}

}  // namespace reach::study
