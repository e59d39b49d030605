#include "reach/study/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace reach::study::svg {

std::string fmt(double v, int decimals) {
  if (!std::isfinite(v)) return "0";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  // "-0.00" → "0.00": the sign of a rounded zero must not depend on noise in the last bit
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

Canvas::Canvas(double width, double height) : w_(width), h_(height) {
  rect(0, 0, width, height, "#ffffff");
}

void Canvas::line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
                  const std::string& dash) {
  ops_.push_back(Op{Op::Kind::line, {x1, x2}, {y1, y2}, 0, width, 0, 0, 1, "", stroke, dash, "", ""});
}

void Canvas::polyline(const std::vector<double>& xs, const std::vector<double>& ys, const std::string& stroke,
                      double width, const std::string& dash) {
  const std::size_t n = std::min(xs.size(), ys.size());
  ops_.push_back(Op{Op::Kind::polyline, {xs.begin(), xs.begin() + static_cast<std::ptrdiff_t>(n)},
                    {ys.begin(), ys.begin() + static_cast<std::ptrdiff_t>(n)}, 0, width, 0, 0, 1, "", stroke, dash, "", ""});
}

void Canvas::rect(double x, double y, double w, double h, const std::string& fill, const std::string& stroke) {
  ops_.push_back(Op{Op::Kind::rect, {x, x + std::max(0.0, w)}, {y, y + std::max(0.0, h)}, 0, 1, 0, 0, 1, fill, stroke, "", "", ""});
}

void Canvas::circle(double cx, double cy, double r, const std::string& fill, const std::string& stroke,
                    double opacity) {
  ops_.push_back(Op{Op::Kind::circle, {cx}, {cy}, r, 1, 0, 0, opacity, fill, stroke, "", "", ""});
}

void Canvas::text(double x, double y, const std::string& s, double size, const std::string& anchor, double rotate,
                  const std::string& fill) {
  ops_.push_back(Op{Op::Kind::text, {x}, {y}, 0, 1, size, rotate, 1, fill, "", "", s, anchor});
}

double Axes::px(double x) const { return left + (x - x_min) / (x_max - x_min) * width; }
double Axes::py(double y) const {
  const double f = (y - y_min) / (y_max - y_min);
  return y_down ? top + f * height : top + (1 - f) * height;
}

namespace {
double nice_step(double range, int n) {
  const double raw = range / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}
int decimals_for(double step) { return step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9)); }
}  // namespace

double nice_ceiling(double v) {
  if (!(v > 0) || !std::isfinite(v)) return 1;
  const double mag = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= v * (1 - 1e-12)) return m * mag;
  return 10 * mag;
}

void Axes::draw(Canvas& c, const std::string& x_label, const std::string& y_label, const std::string& title,
                int n_ticks, bool x_ticks) const {
  c.rect(left, top, width, height, "none", "#444");
  // Ticks over [lo, hi] whichever way an axis runs.
  const double y_lo = std::min(y_min, y_max), y_hi = std::max(y_min, y_max);
  const double x_lo = std::min(x_min, x_max), x_hi = std::max(x_min, x_max);
  const double ys = nice_step(y_hi - y_lo, n_ticks);
  for (double v = std::ceil(y_lo / ys - 1e-9) * ys; v <= y_hi + 1e-9 * ys; v += ys) {
    const double y = py(v);
    c.line(left - 4, y, left, y, "#444");
    c.line(left, y, left + width, y, "#e4e4e4", 0.5);
    c.text(left - 6, y + 4, fmt(v, decimals_for(ys)), 10, "end");
  }
  if (x_ticks) {
    const double xs = nice_step(x_hi - x_lo, n_ticks);
    for (double v = std::ceil(x_lo / xs - 1e-9) * xs; v <= x_hi + 1e-9 * xs; v += xs) {
      const double x = px(v);
      const double base = top + height;
      c.line(x, base, x, base + 4, "#444");
      c.text(x, base + 16, fmt(v, decimals_for(xs)), 10);
    }
  }
  if (!x_label.empty()) c.text(left + width / 2, top + height + 32, x_label, 11);
  if (!y_label.empty()) c.text(left - 42, top + height / 2, y_label, 11, "middle", -90);
  if (!title.empty()) c.text(left + width / 2, top - 8, title, 12);
}

const std::string& method_colour(int method_index) {
  static const std::string colours[] = {"#d62728", "#1f77b4", "#2ca02c"};  // proposed, dav, dv
  return colours[std::clamp(method_index, 0, 2)];
}

}  // namespace reach::study::svg
