#include "reach/study/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/gaze.hpp"
#include "reach/study/report.hpp"
#include "reach/study/svg.hpp"

namespace reach::study {
namespace {

constexpr double kFarPx = 120.0;  // the subjects' near threshold: far steps look at bright stimuli
const char* kMethodNames[] = {"Proposed", "DAV", "DV"};
using svg::fmt;

double& field(eeg::SubjectParams& p, const std::string& name) {
  if (name == "brightness_ratio") return p.brightness_ratio;
  if (name == "ssvep_uv") return p.ssvep_uv;
  if (name == "ssvep_modulation") return p.ssvep_modulation;
  throw InvalidArgument("--sweep parameter", "'" + name + "'", "brightness_ratio | ssvep_uv | ssvep_modulation");
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::string num(double v, int decimals = 2) { return std::isfinite(v) ? fmt(v, decimals) : "–"; }
std::string pct(double v) { return std::isfinite(v) ? fmt(100 * v, 1) + " %" : "–"; }

void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  if (!f) throw Error("study.io", "cannot write " + p.string());
}

SweepPoint run_point(const SweepConfig& config, double value) {
  StudyConfig cfg = config.study;
  cfg.keep_steps = true;  // the histograms and the far-speed figure need them
  cfg.progress = nullptr;
  field(cfg.cohort.base, config.parameter) = value;
  const StudyResult r = run_study(cfg);
  SweepPoint p;
  p.value = value;
  ReportInputs in;
  in.subjects = r.all_subjects();
  in.trials = r.all_trials();
  in.steps = r.all_steps();
  for (const auto& s : in.subjects) {
    p.cca_accuracy += s.cca_accuracy / static_cast<double>(in.subjects.size());
    p.brightness_accuracy += s.brightness_accuracy / static_cast<double>(in.subjects.size());
    p.mean_d_m += s.d_m / static_cast<double>(in.subjects.size());
    p.mean_v_cons_px_s += s.v_cons_px_s / static_cast<double>(in.subjects.size());
  }
  for (const auto& s : r.subjects) {
    p.d_calib_high.insert(p.d_calib_high.end(), s.calib_d_high.data(), s.calib_d_high.data() + s.calib_d_high.size());
    p.d_calib_low.insert(p.d_calib_low.end(), s.calib_d_low.data(), s.calib_d_low.data() + s.calib_d_low.size());
  }
  std::vector<double> far_speed;
  for (const auto& s : in.steps) {
    if (s.method != "proposed" || s.cls < 0) continue;
    const bool far = std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) > kFarPx;
    (far ? p.d_far : p.d_near).push_back(s.d);
    if (far) far_speed.push_back(s.speed_px_s);
  }
  p.far_speed_px_s = mean(far_speed);
  const GazeSummary g = summarise_gaze(in.steps);
  const GazeSummary::Split& bright = g.split[0][0];
  p.bright_steady_d = bright.d_steady;
  p.bright_switch_d = bright.d_switch;
  p.bright_steady_correct_d = bright.d_steady_correct;
  p.bright_switch_share = bright.n_steady + bright.n_switch
                              ? static_cast<double>(bright.n_switch) / (bright.n_steady + bright.n_switch)
                              : std::numeric_limits<double>::quiet_NaN();
  p.deceleration_chance = deceleration_chance(in);
  p.analysis = analyse(in.trials);
  return p;
}

// ---- figures --------------------------------------------------------------------------------

svg::Canvas metrics_figure(const SweepResult& r) {
  struct Panel {
    const char* key;
    const char* title;
    double scale;
    double paper_proposed;
  };
  const Panel panels[] = {{"single_reaching_time_s", "single-target reaching time (s)", 1, 23.37},
                          {"single_last4_distance_px", "last-4 distance, single (px)", 1, 15.87},
                          {"deceleration_success", "successful deceleration (%)", 100, 87.5}};
  svg::Canvas c(960, 380);
  double x0 = 1e300, x1 = -1e300;
  for (const auto& p : r.points) x0 = std::min(x0, 100 * p.brightness_accuracy), x1 = std::max(x1, 100 * p.brightness_accuracy);
  if (!(x1 > x0)) x0 -= 1, x1 += 1;
  const double mx = (x1 - x0) * 0.08;
  for (int i = 0; i < 3; ++i) {
    double ymax = panels[i].paper_proposed;
    for (const auto& p : r.points)
      for (int m = 0; m < 3; ++m) {
        const double v = panels[i].scale * p.analysis.metric(panels[i].key).mean[static_cast<std::size_t>(m)];
        if (std::isfinite(v)) ymax = std::max(ymax, v);
      }
    svg::Axes ax{60 + 310.0 * i, 50, 250, 260, x0 - mx, x1 + mx, 0, svg::nice_ceiling(ymax * 1.1)};
    ax.draw(c, "offline brightness accuracy (%)", "", panels[i].title);
    c.line(ax.px(x0 - mx), ax.py(panels[i].paper_proposed), ax.px(x1 + mx), ax.py(panels[i].paper_proposed),
           svg::method_colour(0), 1, "4,3");
    for (int m = 0; m < 3; ++m) {
      std::vector<double> xs, ys;
      for (const auto& p : r.points) {
        const double v = panels[i].scale * p.analysis.metric(panels[i].key).mean[static_cast<std::size_t>(m)];
        if (!std::isfinite(v)) continue;
        xs.push_back(ax.px(100 * p.brightness_accuracy));
        ys.push_back(ax.py(v));
      }
      if (xs.size() > 1) c.polyline(xs, ys, svg::method_colour(m), 2);
      for (std::size_t k = 0; k < xs.size(); ++k) c.circle(xs[k], ys[k], 3.5, svg::method_colour(m));
    }
  }
  for (int m = 0; m < 3; ++m) {
    c.line(70 + m * 100, 355, 88 + m * 100, 355, svg::method_colour(m), 3);
    c.text(92 + m * 100, 359, kMethodNames[m], 11, "start");
  }
  c.line(380, 355, 398, 355, svg::method_colour(0), 1, "4,3");
  c.text(402, 359, "the paper's proposed method", 11, "start");
  c.text(480, 22, "Sweep of " + r.config.parameter + ": the study's metrics against the offline brightness accuracy", 13);
  return c;
}

svg::Canvas histogram_figure(const SweepResult& r) {
  const int n = static_cast<int>(r.points.size());
  const int cols = std::min(n, 3), rows = (n + cols - 1) / cols;
  svg::Canvas c(60 + 300.0 * cols, 110 + 250.0 * rows);
  constexpr int kBins = 20;
  struct Series {
    const std::vector<double> SweepPoint::*values;
    const char* label;
    const char* colour;
    const char* dash;
  };
  const Series series[] = {{&SweepPoint::d_calib_high, "calibration, bright", "#d62728", ""},
                           {&SweepPoint::d_calib_low, "calibration, dim", "#1f77b4", ""},
                           {&SweepPoint::d_far, "online proposed, far (> 120 px)", "#d62728", "5,3"},
                           {&SweepPoint::d_near, "online proposed, near", "#1f77b4", "5,3"}};
  for (int i = 0; i < n; ++i) {
    const SweepPoint& p = r.points[static_cast<std::size_t>(i)];
    std::vector<std::vector<double>> dens;
    double ymax = 0;
    for (const auto& s : series) {
      std::vector<double> h(kBins, 0.0);
      const auto& v = p.*s.values;
      for (double d : v) h[static_cast<std::size_t>(std::clamp(static_cast<int>((d + 1.0) / 2.0 * kBins), 0, kBins - 1))] += 1;
      for (double& x : h) x = v.empty() ? 0 : x / static_cast<double>(v.size()) / (2.0 / kBins);  // density
      for (double x : h) ymax = std::max(ymax, x);
      dens.push_back(h);
    }
    svg::Axes ax{60 + 300.0 * (i % cols), 50 + 250.0 * (i / cols), 240, 180, -1, 1, 0, svg::nice_ceiling(ymax)};
    ax.draw(c, "d (eq. 7)", "density", r.config.parameter + " " + fmt(p.value, 2) + ": brightness " + pct(p.brightness_accuracy));
    for (std::size_t s = 0; s < dens.size(); ++s) {
      std::vector<double> xs, ys;
      for (int b = 0; b < kBins; ++b) {
        xs.push_back(ax.px(-1.0 + (b + 0.5) * 2.0 / kBins));
        ys.push_back(ax.py(dens[s][static_cast<std::size_t>(b)]));
      }
      c.polyline(xs, ys, series[s].colour, 1.6, series[s].dash);
    }
    c.line(ax.px(p.mean_d_m), ax.py(0), ax.px(p.mean_d_m), ax.py(ax.y_max), "#555", 1, "2,2");
  }
  const double ly = 60 + 250.0 * rows;
  for (int s = 0; s < 4; ++s) {  // two entries a row
    const double x = 60 + (s % 2) * 280.0, y = ly + (s / 2) * 18.0;
    c.line(x, y, x + 20, y, series[s].colour, 2, series[s].dash);
    c.text(x + 24, y + 4, series[s].label, 11, "start");
  }
  c.text(c.width() / 2, 22, "d of the calibration windows and of the online steps (grey: mean d_{m})", 13);
  return c;
}

std::string ordering_label(const std::string& key) {
  if (key == "single_reaching_time_s") return "single-target reaching time, proposed shortest";
  if (key == "multi_reaching_time_s") return "multi-target reaching time, proposed shortest";
  if (key == "single_last4_distance_px") return "last-4 distance (single), proposed smallest";
  return "successful deceleration above 50 % and twice chance";
}

}  // namespace

const std::vector<std::string>& sweep_parameters() {
  static const std::vector<std::string> p{"brightness_ratio", "ssvep_uv", "ssvep_modulation"};
  return p;
}

void SweepConfig::validate() const {
  study.validate();
  if (std::find(sweep_parameters().begin(), sweep_parameters().end(), parameter) == sweep_parameters().end())
    throw InvalidArgument("--sweep parameter", "'" + parameter + "'", "brightness_ratio | ssvep_uv | ssvep_modulation");
  if (values.empty() || values.size() > 20) throw InvalidArgument("--sweep values", std::to_string(values.size()) + " values", "1..20");
  for (double v : values) {
    eeg::SubjectParams p = study.cohort.base;
    field(p, parameter) = v;
    try {
      eeg::validate(p);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument("--sweep " + parameter, detail::to_text(v), std::string("a valid value: ") + e.what());
    }
  }
}

SweepConfig parse_sweep(const std::string& text, StudyConfig study) {
  SweepConfig c;
  c.study = std::move(study);
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= text.size())
    throw InvalidArgument("--sweep", "'" + text + "'", "PARAM=V1,V2,... (e.g. brightness_ratio=1.2,2.5)");
  c.parameter = text.substr(0, eq);
  std::stringstream ss(text.substr(eq + 1));
  for (std::string item; std::getline(ss, item, ',');) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || !std::isfinite(v))
      throw InvalidArgument("--sweep", "'" + item + "'", "numbers separated by commas");
    c.values.push_back(v);
  }
  c.validate();
  return c;
}

SweepResult run_sweep(const SweepConfig& config) {
  config.validate();
  SweepResult r;
  r.config = config;
  for (std::size_t i = 0; i < config.values.size(); ++i) {
    r.points.push_back(run_point(config, config.values[i]));
    if (config.progress) config.progress(static_cast<int>(i + 1), static_cast<int>(config.values.size()));
  }
  return r;
}

std::vector<OrderingAtPoint> paper_orderings(const SweepPoint& p) {
  std::vector<OrderingAtPoint> out;
  for (const char* key : {"single_reaching_time_s", "multi_reaching_time_s", "single_last4_distance_px"}) {
    const MetricResult& m = p.analysis.metric(key);
    bool holds = m.anova && m.anova->p_reported() < 0.05 && m.mean[0] < m.mean[1] && m.mean[0] < m.mean[2];
    for (const PairedT& t : m.pairwise)
      if (t.a == 0) holds = holds && std::isfinite(t.p_holm) && t.p_holm < 0.05;
    out.push_back({key, holds});
  }
  const double d = p.analysis.metric("deceleration_success").mean[0];
  out.push_back({"deceleration_success", std::isfinite(d) && d > 0.5 && std::isfinite(p.deceleration_chance) &&
                                             d > 2 * p.deceleration_chance});
  return out;
}

nlohmann::json sweep_json(const SweepResult& r, double wall_s) {
  using nlohmann::json;
  json points = json::array();
  json first = json::object();
  for (const auto& p : r.points) {
    json s = summary_json(p.analysis, 0.0);
    s.erase("wall_s");
    json o = {{"value", p.value},
              {"brightness_accuracy", p.brightness_accuracy},
              {"cca_accuracy", p.cca_accuracy},
              {"d_m", p.mean_d_m},
              {"v_cons_px_s", p.mean_v_cons_px_s},
              {"proposed_far_speed_px_s", std::isfinite(p.far_speed_px_s) ? json(p.far_speed_px_s) : json(nullptr)},
              {"proposed_bright_steady_d", std::isfinite(p.bright_steady_d) ? json(p.bright_steady_d) : json(nullptr)},
              {"proposed_bright_switch_d", std::isfinite(p.bright_switch_d) ? json(p.bright_switch_d) : json(nullptr)},
              {"proposed_bright_steady_correct_d",
               std::isfinite(p.bright_steady_correct_d) ? json(p.bright_steady_correct_d) : json(nullptr)},
              {"methods", s["methods"]},
              {"anova", s["anova"]},
              {"orderings", json::object()}};
    for (const auto& ord : paper_orderings(p)) {
      o["orderings"][ord.key] = ord.holds;
      // The lowest offline brightness accuracy at which the ordering holds.
      if (!first.contains(ord.key)) first[ord.key] = nullptr;
      if (ord.holds && (first[ord.key].is_null() || p.brightness_accuracy < first[ord.key].get<double>()))
        first[ord.key] = p.brightness_accuracy;
    }
    points.push_back(o);
  }
  return {{"sweep",
           {{"parameter", r.config.parameter},
            {"subjects", r.config.study.subjects},
            {"seed", r.config.study.seed},
            {"points", points},
            {"lowest_brightness_accuracy", first}}},
          {"wall_s", wall_s}};
}

void write_sweep_report(const std::string& dir, const SweepResult& r) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "figures", ec);
  if (ec) throw Error("study.io", "cannot create " + dir + "/figures: " + ec.message());
  std::ostringstream md;
  md << "# SSVEP Reach: the study swept over " << r.config.parameter << "\n\n"
     << r.config.study.subjects << " virtual subjects, seed " << r.config.study.seed << ", gaze path "
     << eeg::to_string(r.config.study.gaze_path) << "; the same targets, orders and EEG noise at every value, only "
     << r.config.parameter << " of the cohort's base subject changes (`reach experiment --sweep`). Means over "
     << "subjects; p of the repeated-measures ANOVA (Greenhouse–Geisser where sphericity is rejected).\n\n"
     << "| " << r.config.parameter << " | CCA | brightness | d_m | v_cons | proposed far speed | single time P / DAV / DV (p) "
     << "| multi time P / DAV / DV (p) | last-4 P / DAV / DV (p) | deceleration (chance) |\n"
     << "|---:|---:|---:|---:|---:|---:|---|---|---|---|\n";
  for (const auto& p : r.points) {
    auto row = [&](const char* key, int dec) {
      const auto& m = p.analysis.metric(key);
      return num(m.mean[0], dec) + " / " + num(m.mean[1], dec) + " / " + num(m.mean[2], dec) + " (" +
             (m.anova ? num(m.anova->p_reported(), 3) : "–") + ")";
    };
    md << "| " << fmt(p.value, 2) << " | " << pct(p.cca_accuracy) << " | " << pct(p.brightness_accuracy) << " | "
       << num(p.mean_d_m, 3) << " | " << num(p.mean_v_cons_px_s) << " | " << num(p.far_speed_px_s) << " | "
       << row("single_reaching_time_s", 2) << " | " << row("multi_reaching_time_s", 1) << " | "
       << row("single_last4_distance_px", 1) << " | " << pct(p.analysis.metric("deceleration_success").mean[0]) << " ("
       << pct(p.deceleration_chance) << ") |\n";
  }
  md << "\n## At which brightness accuracy the paper's orderings appear\n\n"
        "An ordering holds at a point when the proposed method is better than both others by the means, the "
        "ANOVA gives p < .05 and both of its pairwise tests (Holm-adjusted) give p < .05; deceleration holds "
        "above 50 % and twice chance.\n\n";
  for (const char* key : {"single_reaching_time_s", "multi_reaching_time_s", "single_last4_distance_px", "deceleration_success"}) {
    std::vector<const SweepPoint*> holds;
    for (const auto& p : r.points)
      for (const auto& o : paper_orderings(p))
        if (o.key == key && o.holds) holds.push_back(&p);
    std::sort(holds.begin(), holds.end(),
              [](const SweepPoint* a, const SweepPoint* b) { return a->brightness_accuracy < b->brightness_accuracy; });
    md << "- " << ordering_label(key) << ": ";
    if (holds.empty()) {
      md << "does not appear with p < .05 on " << r.config.study.subjects << " subjects anywhere in the range swept ("
         << r.config.parameter << " " << fmt(r.config.values.front(), 2) << "–" << fmt(r.config.values.back(), 2)
         << ", offline brightness accuracy " << pct(std::min_element(r.points.begin(), r.points.end(), [](auto& a, auto& b) {
              return a.brightness_accuracy < b.brightness_accuracy; })->brightness_accuracy)
         << "–" << pct(std::max_element(r.points.begin(), r.points.end(), [](auto& a, auto& b) {
              return a.brightness_accuracy < b.brightness_accuracy; })->brightness_accuracy) << ").\n";
      continue;
    }
    md << "holds from an offline brightness accuracy of " << pct(holds.front()->brightness_accuracy) << " (at "
       << holds.size() << " of " << r.points.size() << " points: ";
    for (std::size_t i = 0; i < holds.size(); ++i)
      md << (i ? ", " : "") << r.config.parameter << " " << fmt(holds[i]->value, 2) << " (brightness "
         << pct(holds[i]->brightness_accuracy) << ", CCA " << pct(holds[i]->cca_accuracy) << ")";
    md << ").\n";
  }
  md << "\n## Why: the proposed method's speed against v_cons\n\n"
        "DAV and DV move at v_cons = f_h(d_m), d_m being the mean d of the bright calibration windows (eq. 13). So far "
        "from the target, where the subject looks at a bright stimulus, the proposed method is faster than DAV and DV "
        "only when its online bright windows' d lies above d_m, and near the target it is slower only as far as the "
        "dim windows' d lies below it. The gap between d_m and the online bright d, decomposed by the virtual "
        "subjects' gaze (steady windows; those decoded as the gazed class, which is what d_m counts; windows "
        "holding a switch):\n\n"
        "| " << r.config.parameter << " | d_m | online bright d, steady gaze | steady, decoded right | with a switch (share) | "
        "proposed far speed − v_cons (px/s) |\n"
        "|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& p : r.points)
    md << "| " << fmt(p.value, 2) << " | " << num(p.mean_d_m, 3) << " | " << num(p.bright_steady_d, 3) << " | "
       << num(p.bright_steady_correct_d, 3) << " | "
       << num(p.bright_switch_d, 3) << " (" << pct(p.bright_switch_share) << ") | "
       << num(p.far_speed_px_s - p.mean_v_cons_px_s) << " |\n";
  md << "\nfigures/sweep_d_histograms shows the calibration windows' d beside the online steps' at each point.\n\n"
        "![metrics](figures/sweep_metrics.png)\n\n![d histograms](figures/sweep_d_histograms.png)\n";
  write_file(fs::path(dir) / "sweep.md", md.str());
  std::vector<std::pair<std::string, svg::Canvas>> figures;
  figures.emplace_back("sweep_metrics", metrics_figure(r));
  figures.emplace_back("sweep_d_histograms", histogram_figure(r));
  for (const auto& [name, canvas] : figures) {
    write_file(fs::path(dir) / "figures" / (name + ".svg"), canvas.str());
    svg::write_png(canvas, (fs::path(dir) / "figures" / (name + ".png")).string());
  }
}

}  // namespace reach::study
