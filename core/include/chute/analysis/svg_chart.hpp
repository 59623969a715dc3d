#pragma once
// A few SVG drawing helpers for the benchmark and campaign charts: axes (linear or log), a frame with
// grid and tick labels, markers, polylines and text. Header-only; the charts decide
// their own layout.
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace svg {

/// Text made safe inside an XML element or attribute, whichever quote the attribute uses.
inline std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '"') o += "&quot;";
    else if (c == '\'') o += "&apos;";
    else o += c;
  }
  return o;
}

/// A round tick step: the smallest of 1, 2, 5 and 10 times a power of ten that is at least `raw` (> 0).
inline double round_step(double raw) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * mag >= raw) return m * mag;
  }
  return 10.0 * mag;
}

inline std::string fmt(double v, int prec = 4) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

/// Maps data values in [lo, hi] onto pixels [p0, p1] (p1 < p0 for an upward y axis).
struct Axis {
  double lo, hi;
  bool log;
  double p0, p1;
  double map(double v) const {
    const double f = log ? (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo)) : (v - lo) / (hi - lo);
    return p0 + f * (p1 - p0);
  }
  bool inside(double v) const { return (log ? v > 0 : true) && v >= std::min(lo, hi) && v <= std::max(lo, hi); }
  /// Tick values: decades (log) or a 1-2-5 step giving about 6 ticks (linear).
  std::vector<double> ticks() const {
    std::vector<double> t;
    const double a = std::min(lo, hi), b = std::max(lo, hi);
    if (log) {
      // decades; 1, 2 and 5 times them where the axis spans less than two decades
      const bool fine = b < 100 * a;
      for (int e = static_cast<int>(std::floor(std::log10(a))); e <= static_cast<int>(std::ceil(std::log10(b))); ++e) {
        for (double m : {1.0, 2.0, 5.0}) {
          const double v = m * std::pow(10.0, e);
          if ((m == 1.0 || fine) && v >= a * (1 - 1e-9) && v <= b * (1 + 1e-9)) t.push_back(v);
        }
      }
      return t;
    }
    const double step = round_step((b - a) / 6.0);
    for (double v = std::ceil(a / step) * step; v <= b + 1e-9 * step; v += step) t.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
    return t;
  }
};

class Doc {
 public:
  Doc(double width, double height) {
    o_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
       << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  }
  void line(double x1, double y1, double x2, double y2, const std::string& stroke, double width = 1,
            const std::string& dash = "") {
    o_ << "<line x1=\"" << x1 << "\" y1=\"" << y1 << "\" x2=\"" << x2 << "\" y2=\"" << y2 << "\" stroke=\"" << stroke
       << "\" stroke-width=\"" << width << "\"";
    if (!dash.empty()) o_ << " stroke-dasharray=\"" << dash << "\"";
    o_ << "/>\n";
  }
  void polyline(const std::vector<std::pair<double, double>>& pts, const std::string& stroke, double width = 1.5,
                const std::string& dash = "") {
    if (pts.size() < 2) return;
    o_ << "<path d=\"";
    for (std::size_t k = 0; k < pts.size(); ++k) o_ << (k ? " L" : "M") << pts[k].first << "," << pts[k].second;
    o_ << "\" fill=\"none\" stroke=\"" << stroke << "\" stroke-width=\"" << width << "\"";
    if (!dash.empty()) o_ << " stroke-dasharray=\"" << dash << "\"";
    o_ << "/>\n";
  }
  void circle(double x, double y, double r, const std::string& fill) {
    o_ << "<circle cx=\"" << x << "\" cy=\"" << y << "\" r=\"" << r << "\" fill=\"" << fill << "\"/>\n";
  }
  void rect(double x, double y, double w, double h, const std::string& fill, const std::string& stroke = "none") {
    o_ << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"" << w << "\" height=\"" << h << "\" fill=\"" << fill
       << "\" stroke=\"" << stroke << "\"/>\n";
  }
  void text(double x, double y, const std::string& s, const std::string& anchor = "start", double size = 12,
            const std::string& fill = "black", double rotate = 0) {
    o_ << "<text x=\"" << x << "\" y=\"" << y << "\" text-anchor=\"" << anchor << "\" font-size=\"" << size
       << "\" fill=\"" << fill << "\"";
    if (rotate != 0) o_ << " transform=\"rotate(" << rotate << " " << x << " " << y << ")\"";
    o_ << ">" << s << "</text>\n";
  }
  /// Frame of a panel spanned by two axes, with grid lines, tick labels and axis titles.
  void frame(const Axis& x, const Axis& y, const std::string& xtitle, const std::string& ytitle,
             const std::string& title) {
    const double l = std::min(x.p0, x.p1), r = std::max(x.p0, x.p1);
    const double t = std::min(y.p0, y.p1), b = std::max(y.p0, y.p1);
    for (double v : x.ticks()) {
      line(x.map(v), t, x.map(v), b, "#ddd");
      text(x.map(v), b + 15, tick_label(v, x.log), "middle", 11);
    }
    for (double v : y.ticks()) {
      line(l, y.map(v), r, y.map(v), "#ddd");
      text(l - 5, y.map(v) + 4, tick_label(v, y.log), "end", 11);
    }
    rect(l, t, r - l, b - t, "none", "black");
    text(0.5 * (l + r), b + 32, xtitle, "middle", 12);
    text(l - 44, 0.5 * (t + b), ytitle, "middle", 12, "black", -90);
    text(0.5 * (l + r), t - 8, title, "middle", 13);
  }
  std::string str() const { return o_.str() + "</svg>\n"; }

 private:
  static std::string tick_label(double v, bool log) {
    if (!log) return fmt(v, 3);
    const int e = static_cast<int>(std::floor(std::log10(v) + 1e-9));
    if (e >= -2 && e <= 3) return fmt(v, 3);
    return "1e" + std::to_string(e);
  }
  std::ostringstream o_;
};

}  // namespace svg
