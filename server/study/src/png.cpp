// The report's figures as PNG (issue 8 §2), drawn from the SVG canvas's display list with
// OpenCV's imgproc and encoded here with zlib: OpenCV's own PNG writer (imgcodecs) would link
// some 120 libraries (GDAL, …) into every `reach` process and cost 0.15 s at each start.
// The only file of the project that includes OpenCV's headers.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <zlib.h>

#include "reach/core/errors.hpp"
#include "reach/study/svg.hpp"

namespace reach::study::svg {
namespace {

// "#rgb" or "#rrggbb" → BGR; false for "none", "" or anything else (nothing is drawn).
bool colour(const std::string& s, cv::Scalar& out) {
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
  out = cv::Scalar(rgb[2], rgb[1], rgb[0]);
  return true;
}

// Hershey fonts are ASCII: spell the few other characters the figures use.
std::string ascii(const std::string& s) {
  static const std::pair<const char*, const char*> map[] = {
      {"σ", "sigma"}, {"ρ", "rho"}, {"α", "alpha"}, {"−", "-"}, {"–", "-"}, {"—", "-"}, {"×", "x"},
      {"·", "*"},     {"≥", ">="},  {"≤", "<="},    {"±", "+/-"}, {"²", "^2"}, {"µ", "u"}, {"°", " deg"}};
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      out += s[i++];
      continue;
    }
    bool found = false;
    for (const auto& [utf8, text] : map) {
      const std::size_t n = std::char_traits<char>::length(utf8);
      if (s.compare(i, n, utf8) == 0) {
        out += text;
        i += n;
        found = true;
        break;
      }
    }
    if (found) continue;
    out += '?';  // skip the rest of an unknown UTF-8 sequence
    ++i;
    while (i < s.size() && (static_cast<unsigned char>(s[i]) & 0xC0) == 0x80) ++i;
  }
  return out;
}

cv::Point pt(double x, double y, double scale) {
  return {static_cast<int>(std::lround(x * scale)), static_cast<int>(std::lround(y * scale))};
}

// "4,3" or "4 3": on/off lengths in canvas px; empty: solid.
std::vector<double> dash_pattern(const std::string& dash) {
  std::vector<double> out;
  std::string cur;
  for (char c : dash + ",") {
    if (c == ',' || c == ' ') {
      if (!cur.empty()) out.push_back(std::max(0.5, std::atof(cur.c_str())));
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (out.size() % 2) out.insert(out.end(), out.begin(), out.end());  // SVG repeats an odd list
  return out;
}

// A polyline, dashed along its whole length as SVG dashes it.
void stroke_path(cv::Mat& img, const std::vector<double>& xs, const std::vector<double>& ys, const cv::Scalar& c,
                 double width, const std::string& dash, double scale) {
  const int thickness = std::max(1, static_cast<int>(std::lround(width * scale)));
  const std::vector<double> pattern = dash_pattern(dash);
  std::size_t seg = 0;
  double left = pattern.empty() ? 0 : pattern[0];  // of the current dash or gap
  for (std::size_t i = 1; i < std::min(xs.size(), ys.size()); ++i) {
    double x0 = xs[i - 1], y0 = ys[i - 1];
    const double x1 = xs[i], y1 = ys[i];
    if (pattern.empty()) {
      cv::line(img, pt(x0, y0, scale), pt(x1, y1, scale), c, thickness, cv::LINE_AA);
      continue;
    }
    double len = std::hypot(x1 - x0, y1 - y0);
    while (len > 1e-12) {
      const double step = std::min(left, len);
      const double f = step / len;
      const double xm = x0 + (x1 - x0) * f, ym = y0 + (y1 - y0) * f;
      if (seg % 2 == 0) cv::line(img, pt(x0, y0, scale), pt(xm, ym, scale), c, thickness, cv::LINE_AA);
      x0 = xm;
      y0 = ym;
      len -= step;
      left -= step;
      if (left <= 1e-12) {
        seg = (seg + 1) % pattern.size();
        left = pattern[seg];
      }
    }
  }
}

// Text with its baseline at (x, y), anchored start/middle/end, rotated by a multiple of 90°
// about (x, y) (the figures rotate only axis labels, by −90°).
void draw_text(cv::Mat& img, const Op& op, const cv::Scalar& c, double scale) {
  const std::string s = ascii(op.text);
  if (s.empty()) return;
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int base = 0;
  const double cap = cv::getTextSize("H", font, 1.0, 1, &base).height;
  const double font_scale = op.size * scale * 0.72 / cap;  // cap height ≈ 0.72 em, as sans-serif
  const int thickness = std::max(1, static_cast<int>(std::lround(op.size * scale / 14.0)));
  const cv::Size size = cv::getTextSize(s, font, font_scale, thickness, &base);
  const double shift = op.anchor == "middle" ? size.width / 2.0 : op.anchor == "end" ? size.width : 0.0;
  const cv::Point at = pt(op.xs[0], op.ys[0], scale);
  const int quarter = static_cast<int>(std::lround(op.rotate / 90.0)) & 3;  // 0, 1 (90°), 2, 3 (−90°)
  if (quarter == 0) {
    cv::putText(img, s, {at.x - static_cast<int>(std::lround(shift)), at.y}, font, font_scale, c, thickness, cv::LINE_AA);
    return;
  }
  // Draw upright on its own white tile, rotate the tile, keep its darker pixels.
  const int pad = thickness + 2;
  cv::Mat tile(size.height + base + 2 * pad, size.width + 2 * pad, img.type(), cv::Scalar::all(255));
  cv::putText(tile, s, {pad, pad + size.height}, font, font_scale, c, thickness, cv::LINE_AA);
  const int baseline_row = pad + size.height;
  const int w = tile.cols, h = tile.rows;
  const int sh = static_cast<int>(std::lround(shift));
  cv::Mat turned;
  cv::Point from, to;  // the text's start on the baseline: in the turned tile, and on the image
  if (quarter == 3) {  // −90°: text runs upwards; the anchor shift moves its start downwards
    cv::rotate(tile, turned, cv::ROTATE_90_COUNTERCLOCKWISE);  // (x, y) → (y, w − 1 − x)
    from = {baseline_row, w - 1 - pad};
    to = {at.x, at.y + sh};
  } else if (quarter == 1) {  // 90°: text runs downwards
    cv::rotate(tile, turned, cv::ROTATE_90_CLOCKWISE);  // (x, y) → (h − 1 − y, x)
    from = {h - 1 - baseline_row, pad};
    to = {at.x, at.y - sh};
  } else {  // 180°: text runs to the left
    cv::rotate(tile, turned, cv::ROTATE_180);  // (x, y) → (w − 1 − x, h − 1 − y)
    from = {w - 1 - pad, h - 1 - baseline_row};
    to = {at.x + sh, at.y};
  }
  const cv::Rect dst(to.x - from.x, to.y - from.y, turned.cols, turned.rows);
  const cv::Rect clipped = dst & cv::Rect(0, 0, img.cols, img.rows);
  if (clipped.empty()) return;
  cv::Mat roi = img(clipped);
  const cv::Mat src = turned(cv::Rect(clipped.x - dst.x, clipped.y - dst.y, clipped.width, clipped.height));
  cv::min(roi, src, roi);
}

// PNG (ISO/IEC 15948): signature, IHDR (8-bit RGB), one IDAT of the zlib-compressed rows,
// each with filter type 1 (Sub), IEND; every chunk with its CRC-32. Deterministic bytes.
std::string encode_png(const cv::Mat& bgr) {
  const auto w = static_cast<std::uint32_t>(bgr.cols), h = static_cast<std::uint32_t>(bgr.rows);
  std::string raw;
  raw.reserve(static_cast<std::size_t>(h) * (1 + 3 * static_cast<std::size_t>(w)));
  for (int y = 0; y < bgr.rows; ++y) {
    raw += '\x01';
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    std::array<std::uint8_t, 3> prev{0, 0, 0};
    for (int x = 0; x < bgr.cols; ++x) {
      const std::array<std::uint8_t, 3> rgb{row[x][2], row[x][1], row[x][0]};
      for (int k = 0; k < 3; ++k) raw += static_cast<char>(static_cast<std::uint8_t>(rgb[k] - prev[k]));
      prev = rgb;
    }
  }
  uLongf packed_n = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_n, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_n, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), 6) != Z_OK)
    throw Error("study.png", "zlib could not compress a " + std::to_string(w) + " x " + std::to_string(h) + " image");
  packed.resize(packed_n);
  auto be32 = [](std::string& out, std::uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8) out += static_cast<char>((v >> shift) & 0xFF);
  };
  std::string png("\x89PNG\r\n\x1a\n", 8);
  auto chunk = [&](const char* type, const std::string& data) {
    be32(png, static_cast<std::uint32_t>(data.size()));
    const std::string body = std::string(type, 4) + data;
    png += body;
    be32(png, static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
  };
  std::string ihdr;
  be32(ihdr, w);
  be32(ihdr, h);
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // depth 8, colour type 2 (RGB), deflate, filters, no interlace
  chunk("IHDR", ihdr);
  chunk("IDAT", packed);
  chunk("IEND", "");
  return png;
}

}  // namespace

void write_png(const Canvas& canvas, const std::string& path, double scale) {
  if (!(scale > 0 && scale <= 8)) throw InvalidArgument("scale", std::to_string(scale), "(0, 8]");
  cv::Mat img(static_cast<int>(std::lround(canvas.height() * scale)), static_cast<int>(std::lround(canvas.width() * scale)),
              CV_8UC3, cv::Scalar::all(255));
  for (const Op& op : canvas.ops()) {
    cv::Scalar fill, stroke;
    const bool has_fill = colour(op.fill, fill), has_stroke = colour(op.stroke, stroke);
    switch (op.kind) {
      case Op::Kind::line:
      case Op::Kind::polyline:
        if (has_stroke) stroke_path(img, op.xs, op.ys, stroke, op.width, op.dash, scale);
        break;
      case Op::Kind::rect: {
        const cv::Point a = pt(op.xs[0], op.ys[0], scale), b = pt(op.xs[1], op.ys[1], scale);
        if (has_fill) cv::rectangle(img, a, b, fill, cv::FILLED);
        if (has_stroke) cv::rectangle(img, a, b, stroke, std::max(1, static_cast<int>(std::lround(scale))), cv::LINE_AA);
        break;
      }
      case Op::Kind::circle: {
        const cv::Point c = pt(op.xs[0], op.ys[0], scale);
        const int r = std::max(1, static_cast<int>(std::lround(op.r * scale)));
        if (has_fill) {
          if (op.opacity >= 1) {
            cv::circle(img, c, r, fill, cv::FILLED, cv::LINE_AA);
          } else {  // blend only the circle's box
            const cv::Rect box = cv::Rect(c.x - r - 1, c.y - r - 1, 2 * r + 3, 2 * r + 3) & cv::Rect(0, 0, img.cols, img.rows);
            if (!box.empty()) {
              cv::Mat roi = img(box), over = roi.clone();
              cv::circle(over, c - box.tl(), r, fill, cv::FILLED, cv::LINE_AA);
              cv::addWeighted(over, std::max(0.0, op.opacity), roi, 1 - std::max(0.0, op.opacity), 0, roi);
            }
          }
        }
        if (has_stroke) cv::circle(img, c, r, stroke, std::max(1, static_cast<int>(std::lround(scale))), cv::LINE_AA);
        break;
      }
      case Op::Kind::text:
        draw_text(img, op, has_fill ? fill : cv::Scalar::all(0), scale);
        break;
    }
  }
  const std::string bytes = encode_png(img);
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) throw Error("study.io", "cannot write " + path);
}

}  // namespace reach::study::svg
