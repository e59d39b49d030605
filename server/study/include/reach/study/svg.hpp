#pragma once
// The report's figures: a canvas of primitives and axes that map data to pixels, written as SVG
// and as PNG by cairo.
//
// The canvas keeps the interface the figure code of report and sweep is written against (colours
// "#rgb", SVG dash lists, text anchors) and records its primitives as plain values, a display
// list; src/render.cpp plays that list onto a cairo context twice, onto cairo's SVG surface
// (str()) and onto an image surface at `scale` pixels per canvas px (write_png). Both outputs
// come from the same cairo paths and the same font, so the PNG is the SVG rasterised. A display
// list rather than a cairo recording surface: cairo's SVG backend emits a recorded source as a
// nested group referenced with <use>, where drawing directly gives one flat document, and a list
// of values needs no cairo object alive inside the canvas (it copies, moves and is built without
// touching cairo). Text is set in the "sans-serif" face fontconfig resolves (DejaVu Sans on
// Debian: fontconfig-config depends on fonts-dejavu-core), so σ, ρ, α, −, × and the like are
// drawn as themselves, and "_{…}" in a text sets what the braces hold as a subscript (v_{cons}).
// The same display list gives the same bytes: cairo prints its numbers from the same doubles,
// and the one global counter in cairo's SVG output (its surface ids) is renumbered per document.
#include <string>
#include <vector>

namespace reach::study::svg {

std::string fmt(double v, int decimals = 2);   // fixed notation, "-0" printed as "0"

// One drawing primitive of a canvas.
struct Op {
  enum class Kind { line, polyline, rect, circle, text };
  Kind kind = Kind::line;
  std::vector<double> xs, ys;  // line: 2 points; polyline: its points; rect: x, y and x + w, y + h;
                               // circle and text: 1 point (px, y down)
  double r = 0, width = 1, size = 12, rotate = 0, opacity = 1;  // radius, stroke width, font size,
                                                                // degrees, fill opacity
  std::string fill, stroke, dash, text, anchor;                 // colours "#rgb"/"#rrggbb"/"none"
};

class Canvas {
public:
  Canvas(double width, double height);
  void line(double x1, double y1, double x2, double y2, const std::string& stroke, double width = 1,
            const std::string& dash = "");
  void polyline(const std::vector<double>& xs, const std::vector<double>& ys, const std::string& stroke,
                double width = 1.5, const std::string& dash = "");
  void rect(double x, double y, double w, double h, const std::string& fill, const std::string& stroke = "none");
  void circle(double cx, double cy, double r, const std::string& fill, const std::string& stroke = "none",
              double opacity = 1);
  // anchor: "start" | "middle" | "end"; rotate: degrees about (x, y); (x, y) on the baseline.
  void text(double x, double y, const std::string& s, double size = 12, const std::string& anchor = "middle",
            double rotate = 0, const std::string& fill = "#000");
  // The whole SVG document (cairo's SVG surface; text as glyph outlines of the font).
  // Throws Error("study.figure") when cairo fails.
  std::string str() const;
  double width() const { return w_; }
  double height() const { return h_; }
  const std::vector<Op>& ops() const { return ops_; }

private:
  double w_, h_;
  std::vector<Op> ops_;
};

// The canvas rendered by cairo (anti-aliased, `scale` pixels per canvas px, scale in (0, 8]) and
// written as an 8-bit RGB PNG by cairo's PNG writer. Throws Error("study.io") naming the path when
// the file cannot be written.
void write_png(const Canvas& canvas, const std::string& path, double scale = 2.0);

// A plotting area at (left, top, width, height) px of a canvas over the data box
// [x_min, x_max] × [y_min, y_max], y upwards unless y_down.
struct Axes {
  double left = 0, top = 0, width = 100, height = 100;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  bool y_down = false;
  double px(double x) const;
  double py(double y) const;
  // Frame, ticks (about n per axis, "nice" steps), tick labels, axis labels and a title.
  void draw(Canvas& c, const std::string& x_label, const std::string& y_label, const std::string& title,
            int n_ticks = 5, bool x_ticks = true) const;
};

// A "nice" upper bound (1, 2, 2.5, 5 × 10^k) ≥ v; 1 for v ≤ 0.
double nice_ceiling(double v);

// Colours of the three methods (proposed, dav, dv).
const std::string& method_colour(int method_index);

}  // namespace reach::study::svg
