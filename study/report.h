// The study's outputs: study.csv, study.json and report.html (inline SVG plots, PNG images and
// false-colour error maps in images/). All written atomically.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "study/study.h"

namespace caustic::study {

/// The plots report.html holds, one <svg> each, in order.
const std::vector<std::string>& figure_names();

std::string to_csv(const StudyResult& result);
nlohmann::json to_json(const StudyResult& result);
/// Refers to images/<n>.png files that write_report writes beside it.
std::string to_html(const StudyResult& result);

/// Writes DIR/study.csv, study.json, report.html and images/*.png; creates DIR (its parent
/// must exist). Throws std::runtime_error.
void write_report(const std::string& dir, const StudyResult& result);

/// Per variant: the log-log slopes of MSE and of bias² against the mean seconds per render,
/// least-squares over its budgets (study/metrics.h loglog_slope; NaN when fewer than two
/// budgets have a positive figure).
struct Slope {
  std::string variant;
  double mse = 0, bias2 = 0;
  int budgets = 0;
};
std::vector<Slope> time_slopes(const StudyResult& result);

/// A human-readable table of the rows and the variants' slopes, for stderr.
std::string summary_table(const StudyResult& result);

}  // namespace caustic::study
