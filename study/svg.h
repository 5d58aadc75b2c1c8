// Plots for the study report as inline SVG text (drawn here: no scripts, no network).
#pragma once

#include <string>
#include <vector>

namespace caustic::study::svg {

/// One line of a log-log plot; points with mark[i] are drawn filled and larger.
struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<bool> mark;
};

/// Log-log line plot. Non-positive values cannot be placed on log axes and are left out (the
/// caption should say so). Returns an <svg> element.
std::string loglog(const std::string& title, const std::string& x_label, const std::string& y_label,
                   const std::vector<Series>& series);

/// A bar made of stacked parts (values >= 0; negative parts are drawn as 0), with a label under
/// it and a note above it.
struct Bar {
  std::string label, note;
  std::vector<double> parts;
};
struct BarGroup {
  std::string name;
  std::vector<Bar> bars;
};

/// Vertical stacked bars in groups, each bar scaled to 100 % of its total (shares).
std::string share_bars(const std::string& title, const std::vector<std::string>& part_names,
                       const std::vector<BarGroup>& groups);

/// Horizontal stacked bars on a common linear axis (e.g. seconds per pass).
std::string horizontal_bars(const std::string& title, const std::string& x_label,
                            const std::vector<std::string>& part_names,
                            const std::vector<Bar>& bars);

/// The palette colour of series / part i.
std::string colour(size_t i);
/// Escapes &, <, >, " for HTML and SVG text.
std::string escape(const std::string& text);
/// A number with `digits` significant digits.
std::string num(double x, int digits = 3);

}  // namespace caustic::study::svg
