// A canvas's display list drawn with cairo: onto cairo's SVG surface for Canvas::str() and onto
// an RGB image surface for write_png, which cairo's PNG writer (libpng) encodes. The only file of
// the project that includes cairo's headers.
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "reach/core/errors.hpp"
#include "reach/study/svg.hpp"

namespace reach::study::svg {
namespace {

constexpr double kPi = 3.14159265358979323846;
// fontconfig's generic family: DejaVu Sans on a Debian machine with cairo, which covers the
// Greek and mathematical characters the figures use.
constexpr const char* kFontFamily = "sans-serif";
// A subscript's size and how far its baseline drops, as fractions of the text's size.
constexpr double kSubscriptSize = 0.7, kSubscriptDrop = 0.22;

struct Rgb {
  double r = 0, g = 0, b = 0;
};

// "#rgb" or "#rrggbb"; false for "none", "" or anything else (nothing is drawn).
bool colour(const std::string& s, Rgb& out) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  int rgb[3];
  if (s.size() == 7 && s[0] == '#') {
    for (int i = 0; i < 3; ++i) {
      const int hi = hex(s[1 + 2 * i]), lo = hex(s[2 + 2 * i]);
      if (hi < 0 || lo < 0) return false;
      rgb[i] = hi * 16 + lo;
    }
  } else if (s.size() == 4 && s[0] == '#') {
    for (int i = 0; i < 3; ++i) {
      const int v = hex(s[1 + i]);
      if (v < 0) return false;
      rgb[i] = v * 17;
    }
  } else {
    return false;
  }
  out = {rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0};
  return true;
}

// "4,3" or "4 3": on/off lengths in canvas px; empty: solid. An odd list repeats, as in SVG.
std::vector<double> dash_pattern(const std::string& dash) {
  std::vector<double> out;
  std::string cur;
  for (char c : dash + ",") {
    if (c == ',' || c == ' ') {
      if (!cur.empty()) out.push_back(std::max(0.0, std::atof(cur.c_str())));
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (out.size() % 2) out.insert(out.end(), out.begin(), out.end());
  double total = 0;
  for (double d : out) total += d;
  if (!(total > 0)) out.clear();  // all zero: SVG draws the line solid, cairo would refuse it
  return out;
}

// A text split into its plain runs and its "_{…}" subscripts.
struct Run {
  std::string text;
  bool subscript = false;
};
std::vector<Run> runs(const std::string& s) {
  std::vector<Run> out;
  std::size_t i = 0;
  while (i < s.size()) {
    const std::size_t open = s.find("_{", i);
    const std::size_t close = open == std::string::npos ? std::string::npos : s.find('}', open + 2);
    if (close == std::string::npos) {
      out.push_back({s.substr(i), false});
      break;
    }
    if (open > i) out.push_back({s.substr(i, open - i), false});
    out.push_back({s.substr(open + 2, close - open - 2), true});
    i = close + 1;
  }
  return out;
}

void set_size(cairo_t* cr, double size, bool subscript) {
  cairo_set_font_size(cr, subscript ? size * kSubscriptSize : size);
}

// Text with its baseline at (x, y), anchored by its advance width as SVG's text-anchor is, and
// rotated by any angle about (x, y).
void draw_text(cairo_t* cr, const Op& op, const Rgb& c) {
  const std::vector<Run> parts = runs(op.text);
  double advance = 0;
  for (const Run& run : parts) {
    set_size(cr, op.size, run.subscript);
    cairo_text_extents_t e;
    cairo_text_extents(cr, run.text.c_str(), &e);
    advance += e.x_advance;
  }
  const double shift = op.anchor == "middle" ? advance / 2 : op.anchor == "end" ? advance : 0.0;
  cairo_save(cr);
  cairo_translate(cr, op.xs[0], op.ys[0]);
  if (op.rotate != 0) cairo_rotate(cr, op.rotate * kPi / 180.0);
  cairo_set_source_rgb(cr, c.r, c.g, c.b);
  cairo_move_to(cr, -shift, 0);
  for (const Run& run : parts) {
    set_size(cr, op.size, run.subscript);
    const double drop = run.subscript ? op.size * kSubscriptDrop : 0.0;
    cairo_rel_move_to(cr, 0, drop);
    cairo_show_text(cr, run.text.c_str());
    cairo_rel_move_to(cr, 0, -drop);
  }
  cairo_restore(cr);
}

void stroke_with(cairo_t* cr, const Rgb& c, double width, const std::string& dash) {
  const std::vector<double> pattern = dash_pattern(dash);
  cairo_set_source_rgb(cr, c.r, c.g, c.b);
  cairo_set_line_width(cr, width);
  cairo_set_dash(cr, pattern.data(), static_cast<int>(pattern.size()), 0);
  cairo_stroke(cr);
}

// Every primitive in order, in canvas px, with SVG's defaults: butt caps, miter joins with a
// limit of 4, a stroke 1 px wide on rectangles and circles.
void play(cairo_t* cr, const Canvas& canvas) {
  // Unhinted outlines and metrics: text has the same advance at every scale, so the PNG lays
  // out like the SVG, and fontconfig's local settings do not change the bytes.
  cairo_font_options_t* options = cairo_font_options_create();
  cairo_font_options_set_hint_style(options, CAIRO_HINT_STYLE_NONE);
  cairo_font_options_set_hint_metrics(options, CAIRO_HINT_METRICS_OFF);
  cairo_font_options_set_antialias(options, CAIRO_ANTIALIAS_GRAY);
  cairo_set_font_options(cr, options);
  cairo_font_options_destroy(options);
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_MITER);
  cairo_set_miter_limit(cr, 4);
  for (const Op& op : canvas.ops()) {
    Rgb fill, stroke;
    const bool has_fill = colour(op.fill, fill), has_stroke = colour(op.stroke, stroke);
    cairo_new_path(cr);
    switch (op.kind) {
      case Op::Kind::line:
      case Op::Kind::polyline:
        if (!has_stroke || op.xs.size() < 2) break;
        cairo_move_to(cr, op.xs[0], op.ys[0]);
        for (std::size_t i = 1; i < op.xs.size(); ++i) cairo_line_to(cr, op.xs[i], op.ys[i]);
        stroke_with(cr, stroke, op.width, op.dash);
        break;
      case Op::Kind::rect:
        cairo_rectangle(cr, op.xs[0], op.ys[0], op.xs[1] - op.xs[0], op.ys[1] - op.ys[0]);
        if (has_fill) {
          cairo_set_source_rgb(cr, fill.r, fill.g, fill.b);
          cairo_fill_preserve(cr);
        }
        if (has_stroke) stroke_with(cr, stroke, 1, "");
        break;
      case Op::Kind::circle:
        cairo_arc(cr, op.xs[0], op.ys[0], std::max(0.0, op.r), 0, 2 * kPi);
        if (has_fill) {
          cairo_set_source_rgba(cr, fill.r, fill.g, fill.b, std::clamp(op.opacity, 0.0, 1.0));
          cairo_fill_preserve(cr);
        }
        if (has_stroke) stroke_with(cr, stroke, 1, "");
        break;
      case Op::Kind::text:
        if (!has_fill) fill = Rgb{};
        draw_text(cr, op, fill);
        break;
    }
  }
  cairo_new_path(cr);
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using Surface = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using Context = std::unique_ptr<cairo_t, ContextDeleter>;

void check(cairo_status_t status, const std::string& what) {
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error("study.figure", "cairo could not " + what + ": " + cairo_status_to_string(status));
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// cairo names each surface it writes "surface<N>" after a counter global to the process, so the
// same figure drawn twice would differ there: number them per document, in order of appearance.
std::string renumber_surfaces(const std::string& doc) {
  static const std::string key = "surface";
  std::vector<std::string> seen;
  std::string out;
  out.reserve(doc.size());
  std::size_t i = 0;
  while (i < doc.size()) {
    const std::size_t at = doc.find(key, i);
    if (at == std::string::npos) {
      out.append(doc, i, std::string::npos);
      break;
    }
    std::size_t end = at + key.size();
    while (end < doc.size() && doc[end] >= '0' && doc[end] <= '9') ++end;
    const bool quoted = at > 0 && (doc[at - 1] == '"' || doc[at - 1] == '#');
    out.append(doc, i, at - i);
    if (!quoted || end == at + key.size()) {
      out.append(doc, at, end - at);
    } else {
      const std::string id = doc.substr(at + key.size(), end - at - key.size());
      auto it = std::find(seen.begin(), seen.end(), id);
      if (it == seen.end()) it = seen.insert(seen.end(), id);
      out += key + std::to_string(it - seen.begin() + 1);
    }
    i = end;
  }
  return out;
}

}  // namespace

std::string Canvas::str() const {
  std::string doc;
  {
    Surface surface(cairo_svg_surface_create_for_stream(append, &doc, w_, h_));
    check(cairo_surface_status(surface.get()), "create an SVG surface");
    cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_USER);  // width="520", px like the viewBox
    Context cr(cairo_create(surface.get()));
    play(cr.get(), *this);
    check(cairo_status(cr.get()), "draw the figure");
    cr.reset();
    cairo_surface_finish(surface.get());
    check(cairo_surface_status(surface.get()), "write the SVG document");
  }
  return renumber_surfaces(doc);
}

void write_png(const Canvas& canvas, const std::string& path, double scale) {
  if (!(scale > 0 && scale <= 8)) throw InvalidArgument("scale", std::to_string(scale), "(0, 8]");
  const int w = std::max(1, static_cast<int>(std::lround(canvas.width() * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(canvas.height() * scale)));
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h));
  check(cairo_surface_status(surface.get()), "create a " + std::to_string(w) + " x " + std::to_string(h) + " image");
  Context cr(cairo_create(surface.get()));
  cairo_set_source_rgb(cr.get(), 1, 1, 1);
  cairo_paint(cr.get());
  cairo_scale(cr.get(), scale, scale);
  play(cr.get(), canvas);
  check(cairo_status(cr.get()), "draw the figure");
  cr.reset();
  cairo_surface_flush(surface.get());
  const cairo_status_t status = cairo_surface_write_to_png(surface.get(), path.c_str());
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error("study.io", "cannot write " + path + ": " + cairo_status_to_string(status));
}

}  // namespace reach::study::svg
