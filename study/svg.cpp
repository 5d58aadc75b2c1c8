#include "study/svg.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace caustic::study::svg {

namespace {

constexpr double kW = 720, kH = 400, kLeft = 80, kRight = 270, kTop = 40, kBottom = 60;

std::string header(double w, double h, const std::string& title) {
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
    << "\" viewBox=\"0 0 " << w << " " << h << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << w / 2 << "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">"
    << escape(title) << "</text>\n";
  return s.str();
}

/// Decades covering [lo, hi] (both > 0), at least one.
std::pair<double, double> log_range(double lo, double hi) {
  double a = std::floor(std::log10(lo)), b = std::ceil(std::log10(hi));
  if (b <= a) b = a + 1;
  return {a, b};
}

std::string legend(const std::vector<std::string>& names, double x, double y, bool lines) {
  std::ostringstream s;
  for (size_t i = 0; i < names.size(); ++i) {
    double yy = y + 18.0 * i;
    if (lines)
      s << "<line x1=\"" << x << "\" y1=\"" << yy << "\" x2=\"" << x + 20 << "\" y2=\"" << yy
        << "\" stroke=\"" << colour(i) << "\" stroke-width=\"2\"/>";
    else
      s << "<rect x=\"" << x << "\" y=\"" << yy - 6 << "\" width=\"20\" height=\"12\" fill=\""
        << colour(i) << "\"/>";
    s << "<text x=\"" << x + 26 << "\" y=\"" << yy + 4 << "\">" << escape(names[i]) << "</text>\n";
  }
  return s.str();
}

}  // namespace

std::string colour(size_t i) {
  static const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return palette[i % 10];
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string num(double x, int digits) {
  if (!std::isfinite(x)) return x > 0 ? "inf" : (x < 0 ? "-inf" : "n/a");
  std::ostringstream s;
  s.precision(digits);
  s << x;
  return s.str();
}

namespace {

/// A point a log-log plot can place: both coordinates positive and finite.
bool on_log_axes(double x, double y) {
  return x > 0 && y > 0 && std::isfinite(x) && std::isfinite(y);
}

/// A log-log plot's frame: decades [xa, xb] and [ya, yb] covering every placeable point (1 to
/// 10 on both axes when there is none), and the map from values to SVG coordinates.
struct LogFrame {
  double xa, xb, ya, yb;
  double pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  double px(double x) const { return kLeft + (std::log10(x) - xa) / (xb - xa) * pw; }
  double py(double y) const { return kTop + ph - (std::log10(y) - ya) / (yb - ya) * ph; }
};

LogFrame log_frame(const std::vector<Series>& series) {
  double x_lo = INFINITY, x_hi = 0, y_lo = INFINITY, y_hi = 0;
  for (const Series& s : series)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (on_log_axes(s.x[i], s.y[i])) {
        x_lo = std::min(x_lo, s.x[i]), x_hi = std::max(x_hi, s.x[i]);
        y_lo = std::min(y_lo, s.y[i]), y_hi = std::max(y_hi, s.y[i]);
      }
  if (!(x_hi > 0)) x_lo = 1, x_hi = 10, y_lo = 1, y_hi = 10;
  auto [xa, xb] = log_range(x_lo, x_hi);
  auto [ya, yb] = log_range(y_lo, y_hi);
  return {xa, xb, ya, yb};
}

/// The plot's box, a grid line and label per decade, and the axis labels.
std::string log_axes(const LogFrame& f, const std::string& x_label, const std::string& y_label) {
  std::ostringstream s;
  s << "<rect x=\"" << kLeft << "\" y=\"" << kTop << "\" width=\"" << f.pw << "\" height=\"" << f.ph
    << "\" fill=\"none\" stroke=\"#444\"/>\n";
  for (double d = f.xa; d <= f.xb; ++d) {
    double x = kLeft + (d - f.xa) / (f.xb - f.xa) * f.pw;
    s << "<line x1=\"" << x << "\" y1=\"" << kTop << "\" x2=\"" << x << "\" y2=\"" << kTop + f.ph
      << "\" stroke=\"#ddd\"/><text x=\"" << x << "\" y=\"" << kTop + f.ph + 16
      << "\" text-anchor=\"middle\">" << num(std::pow(10.0, d)) << "</text>\n";
  }
  for (double d = f.ya; d <= f.yb; ++d) {
    double y = kTop + f.ph - (d - f.ya) / (f.yb - f.ya) * f.ph;
    s << "<line x1=\"" << kLeft << "\" y1=\"" << y << "\" x2=\"" << kLeft + f.pw << "\" y2=\"" << y
      << "\" stroke=\"#ddd\"/><text x=\"" << kLeft - 6 << "\" y=\"" << y + 4
      << "\" text-anchor=\"end\">" << num(std::pow(10.0, d)) << "</text>\n";
  }
  s << "<text x=\"" << kLeft + f.pw / 2 << "\" y=\"" << kH - 18 << "\" text-anchor=\"middle\">"
    << escape(x_label) << "</text>\n<text transform=\"translate(16," << kTop + f.ph / 2
    << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label) << "</text>\n";
  return s.str();
}

/// Series k's line through its placeable points, and a circle on each (filled where marked).
std::string log_series(const LogFrame& f, const Series& se, size_t k) {
  std::ostringstream s, path;
  for (size_t i = 0; i < se.x.size(); ++i)
    if (on_log_axes(se.x[i], se.y[i]))
      path << (path.tellp() > 0 ? " L" : "M") << f.px(se.x[i]) << " " << f.py(se.y[i]);
  if (path.tellp() > 0)
    s << "<path d=\"" << path.str() << "\" fill=\"none\" stroke=\"" << colour(k)
      << "\" stroke-width=\"2\"/>\n";
  for (size_t i = 0; i < se.x.size(); ++i)
    if (on_log_axes(se.x[i], se.y[i])) {
      bool m = i < se.mark.size() && se.mark[i];
      s << "<circle cx=\"" << f.px(se.x[i]) << "\" cy=\"" << f.py(se.y[i]) << "\" r=\""
        << (m ? 5 : 3) << "\" fill=\"" << (m ? colour(k) : "white") << "\" stroke=\"" << colour(k)
        << "\" stroke-width=\"1.5\"/>\n";
    }
  return s.str();
}

}  // namespace

std::string loglog(const std::string& title, const std::string& x_label, const std::string& y_label,
                   const std::vector<Series>& series) {
  const LogFrame f = log_frame(series);
  std::ostringstream s;
  s << header(kW, kH, title) << log_axes(f, x_label, y_label);
  std::vector<std::string> names;
  for (size_t k = 0; k < series.size(); ++k) {
    names.push_back(series[k].name);
    s << log_series(f, series[k], k);
  }
  s << legend(names, kW - kRight + 12, kTop + 10, true) << "</svg>\n";
  return s.str();
}

std::string share_bars(const std::string& title, const std::vector<std::string>& part_names,
                       const std::vector<BarGroup>& groups) {
  size_t bars = 0;
  for (const BarGroup& g : groups) bars += g.bars.size();
  const double bar_w = 30, gap = 10, group_gap = 40, top = kTop + 60;
  const double pw = std::max(300.0, bars * (bar_w + gap) + groups.size() * group_gap);
  const double w = kLeft + pw + kRight, h = kH + 100, ph = h - top - kBottom - 70;
  std::ostringstream s;
  s << header(w, h, title);
  const double kTop = top;  // plot area below the notes
  for (int t = 0; t <= 4; ++t) {
    double y = kTop + ph - t / 4.0 * ph;
    s << "<line x1=\"" << kLeft << "\" y1=\"" << y << "\" x2=\"" << kLeft + pw << "\" y2=\"" << y
      << "\" stroke=\"#ddd\"/><text x=\"" << kLeft - 6 << "\" y=\"" << y + 4
      << "\" text-anchor=\"end\">" << 25 * t << " %</text>\n";
  }
  s << "<text transform=\"translate(16," << kTop + ph / 2
    << ") rotate(-90)\" text-anchor=\"middle\">share of the MSE</text>\n";
  double x = kLeft + group_gap / 2;
  for (const BarGroup& g : groups) {
    const double gx = x;
    for (const Bar& b : g.bars) {
      double total = 0;
      for (double p : b.parts) total += std::max(0.0, p);
      double y = kTop + ph;
      for (size_t k = 0; k < b.parts.size(); ++k) {
        double hh = total > 0 ? std::max(0.0, b.parts[k]) / total * ph : 0;
        y -= hh;
        s << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"" << bar_w << "\" height=\"" << hh
          << "\" fill=\"" << colour(k) << "\"/>\n";
      }
      s << "<text transform=\"translate(" << x + bar_w / 2 + 4 << "," << kTop + ph + 8
        << ") rotate(60)\" font-size=\"10\">" << escape(b.label) << "</text>\n";
      s << "<text transform=\"translate(" << x + bar_w / 2 + 3 << "," << kTop - 4
        << ") rotate(-60)\" font-size=\"10\">" << escape(b.note) << "</text>\n";
      x += bar_w + gap;
    }
    // the group's name, one word per line
    std::istringstream words(g.name);
    std::string word;
    for (int line = 0; words >> word; ++line)
      s << "<text x=\"" << (gx + x - gap) / 2 << "\" y=\"" << h - 48 + 13 * line
        << "\" text-anchor=\"middle\" font-size=\"11\">" << escape(word) << "</text>\n";
    x += group_gap;
  }
  s << legend(part_names, kLeft + pw + 12, kTop + 10, false) << "</svg>\n";
  return s.str();
}

std::string horizontal_bars(const std::string& title, const std::string& x_label,
                            const std::vector<std::string>& part_names,
                            const std::vector<Bar>& bars) {
  const double bar_h = 20, gap = 10, label_w = 220;
  const double ph = std::max(60.0, bars.size() * (bar_h + gap));
  const double pw = 360, w = label_w + pw + kRight, h = kTop + ph + kBottom;
  double max_total = 0;
  for (const Bar& b : bars) {
    double t = 0;
    for (double p : b.parts) t += std::max(0.0, p);
    max_total = std::max(max_total, t);
  }
  if (!(max_total > 0)) max_total = 1;
  std::ostringstream s;
  s << header(w, h, title);
  for (int t = 0; t <= 4; ++t) {
    double x = label_w + t / 4.0 * pw;
    s << "<line x1=\"" << x << "\" y1=\"" << kTop << "\" x2=\"" << x << "\" y2=\"" << kTop + ph
      << "\" stroke=\"#ddd\"/><text x=\"" << x << "\" y=\"" << kTop + ph + 16
      << "\" text-anchor=\"middle\">" << num(max_total * t / 4) << "</text>\n";
  }
  s << "<text x=\"" << label_w + pw / 2 << "\" y=\"" << h - 16 << "\" text-anchor=\"middle\">"
    << escape(x_label) << "</text>\n";
  double y = kTop + gap / 2;
  for (const Bar& b : bars) {
    s << "<text x=\"" << label_w - 6 << "\" y=\"" << y + bar_h / 2 + 4 << "\" text-anchor=\"end\">"
      << escape(b.label) << "</text>\n";
    double x = label_w;
    for (size_t k = 0; k < b.parts.size(); ++k) {
      double ww = std::max(0.0, b.parts[k]) / max_total * pw;
      s << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"" << ww << "\" height=\"" << bar_h
        << "\" fill=\"" << colour(k) << "\"/>\n";
      x += ww;
    }
    y += bar_h + gap;
  }
  s << legend(part_names, label_w + pw + 12, kTop + 10, false) << "</svg>\n";
  return s.str();
}

}  // namespace caustic::study::svg
