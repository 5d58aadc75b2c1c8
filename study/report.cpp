#include "study/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/image_io.h"
#include "core/stats.h"
#include "study/svg.h"

namespace caustic::study {

namespace {

namespace fs = std::filesystem;
using svg::escape;
using svg::num;

const char* kRadiance2 = "(W m^-2 sr^-1)^2";
const char* kRest = "rest of render()";

std::string budget_unit(const StudyResult& r) {
  return r.spec.budget_kind == BudgetKind::Seconds ? "s" : "spp";
}

std::vector<std::string> variant_order(const StudyResult& r) {
  std::vector<std::string> out;
  for (const Row& row : r.rows)
    if (std::find(out.begin(), out.end(), row.variant) == out.end()) out.push_back(row.variant);
  return out;
}

/// Seconds by pass for one row: every pass but "render" (the whole call), and the rest.
std::vector<PassTime> breakdown(const Row& row) {
  std::vector<PassTime> out;
  double sum = 0;
  for (const PassTime& p : row.passes)
    if (p.name != "render") {
      out.push_back(p);
      sum += p.seconds;
    }
  out.push_back({kRest, std::max(0.0, row.seconds - sum)});
  return out;
}

std::vector<std::string> pass_names(const StudyResult& r) {
  std::vector<std::string> names;
  for (const Row& row : r.rows)
    for (const PassTime& p : breakdown(row))
      if (p.name != kRest && std::find(names.begin(), names.end(), p.name) == names.end())
        names.push_back(p.name);
  names.push_back(kRest);
  return names;
}

double pass_seconds(const Row& row, const std::string& name) {
  for (const PassTime& p : breakdown(row))
    if (p.name == name) return p.seconds;
  return 0;
}

double srgb_to_linear(double v) {
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

/// Viridis-like colour ramp, t in [0, 1], linear RGB (write_png applies the sRGB curve).
Color ramp(double t) {
  static const double stops[5][3] = {{0x44, 0x01, 0x54},
                                     {0x3b, 0x52, 0x8b},
                                     {0x21, 0x91, 0x8c},
                                     {0x5e, 0xc9, 0x62},
                                     {0xfd, 0xe7, 0x25}};
  t = std::clamp(t, 0.0, 1.0) * 4;
  int i = std::min(3, static_cast<int>(t));
  double f = t - i;
  Color c;
  for (int k = 0; k < 3; ++k)
    c[k] =
        static_cast<float>(srgb_to_linear(((1 - f) * stops[i][k] + f * stops[i + 1][k]) / 255.0));
  return c;
}

Image to_image(const Rgb& rgb, double exposure) {
  Image img{rgb.width, rgb.height, {"R", "G", "B"}, {}, {}};
  img.pixels.reserve(rgb.v.size());
  for (double v : rgb.v) img.pixels.push_back(static_cast<float>(v * exposure));
  return img;
}

/// Colour scale of the error maps: log10 of per-pixel MSE over four decades below the largest.
struct ErrorScale {
  double lo = 1e-4, hi = 1;
};

ErrorScale error_scale(const StudyResult& r) {
  double hi = 0;
  for (const Row& row : r.rows)
    for (double e : row.error_map) hi = std::max(hi, e);
  if (!(hi > 0)) hi = 1;
  return {hi * 1e-4, hi};
}

Image error_image(const Row& row, int width, int height, ErrorScale s) {
  Image img{width, height, {"R", "G", "B"}, {}, {}};
  for (double e : row.error_map) {
    double t = e > s.lo ? std::log10(e / s.lo) / std::log10(s.hi / s.lo) : 0.0;
    Color c = ramp(t);
    for (int k = 0; k < 3; ++k) img.pixels.push_back(c[k]);
  }
  return img;
}

double exposure_of(const StudyResult& r) {
  double m = r.reference_info.mean;
  return m > 0 ? 0.5 / m : 1.0;
}

}  // namespace

std::vector<Slope> time_slopes(const StudyResult& r) {
  std::vector<Slope> out;
  for (const std::string& v : variant_order(r)) {
    std::vector<double> t, mse, bias2;
    for (const Row& row : r.rows)
      if (row.variant == v) {
        t.push_back(row.seconds);
        mse.push_back(row.err.mse);
        bias2.push_back(row.err.bias2);
      }
    out.push_back({v, loglog_slope(t, mse), loglog_slope(t, bias2), static_cast<int>(t.size())});
  }
  return out;
}

const std::vector<std::string>& figure_names() {
  static const std::vector<std::string> names = {"error-vs-time", "efficiency-vs-time",
                                                 "bias-variance", "pass-times"};
  return names;
}

std::string to_csv(const StudyResult& r) {
  std::ostringstream s;
  s.precision(9);
  const std::string u = budget_unit(r), q = std::string(" [") + kRadiance2 + "]";
  const auto passes = pass_names(r);
  s << "variant,method,param,value,budget [" << u
    << "],repeats,seconds [s],seconds_min [s],seconds_max [s],spp"
    << ",mse" << q << ",rmse [W m^-2 sr^-1],rel_mse,bias2" << q << ",bias2_stderr" << q
    << ",bias2_z,bias2_p,variance" << q << ",variance_stderr" << q
    << ",rel_bias2,rel_variance,residual" << q << ",reference_noise" << q
    << ",mean [W m^-2 sr^-1],reference_mean [W m^-2 sr^-1],efficiency [1/(" << kRadiance2
    << " s)],pareto";
  for (const std::string& p : passes) s << ",pass " << p << " [s]";
  s << "\n";
  for (const Row& row : r.rows) {
    const ErrorFigures& e = row.err;
    s << '"' << row.variant << "\"," << row.method << "," << row.param << "," << row.value << ","
      << row.budget << "," << r.spec.repeats << "," << row.seconds << "," << row.seconds_min << ","
      << row.seconds_max << "," << row.spp << "," << e.mse << "," << std::sqrt(std::max(0.0, e.mse))
      << "," << e.rel_mse << "," << e.bias2 << "," << e.bias2_stderr << "," << e.bias2_z << ","
      << e.bias2_p << "," << e.variance << "," << e.variance_stderr << "," << e.rel_bias2 << ","
      << e.rel_variance << "," << e.residual << "," << e.reference_noise << "," << e.mean << ","
      << e.reference_mean << "," << row.efficiency << "," << (row.pareto ? "yes" : "no");
    for (const std::string& p : passes) s << "," << pass_seconds(row, p);
    s << "\n";
  }
  return s.str();
}

nlohmann::json to_json(const StudyResult& r) {
  using nlohmann::json;
  const StudySpec& sp = r.spec;
  json j;
  j["title"] = sp.title;
  j["preset"] = sp.preset;
  j["scene"] = sp.scene;
  j["width"] = r.width;
  j["height"] = r.height;
  j["budget_kind"] = sp.budget_kind == BudgetKind::Seconds ? "equal time" : "equal samples";
  j["budget_unit"] = budget_unit(r);
  j["budgets"] = sp.budgets;
  j["repeats"] = sp.repeats;
  j["seeds"] = "repeat r uses seed " + std::to_string(sp.seed) + " + r";
  j["traversal"] = std::string(traversal_name(sp.traversal));
  const ReferenceInfo& ri = r.reference_info;
  j["reference"] = {{"kind", ri.kind},
                    {"description", ri.description},
                    {"seconds", ri.seconds},
                    {"spp", ri.spp},
                    {"noise", ri.noise},
                    {"noise_rmse", std::sqrt(ri.noise)},
                    {"noise_known", ri.noise_known},
                    {"mean", ri.mean}};
  j["units"] = {
      {"radiance", "W m^-2 sr^-1"},
      {"mse, bias2, variance, residual, reference noise", kRadiance2},
      {"rel_*", "dimensionless: each pixel's term / (reference^2 + 0.01 (W m^-2 sr^-1)^2)"},
      {"seconds", "s (wall time of one render() call)"},
      {"efficiency", std::string("1/(") + kRadiance2 + " s)"}};
  j["figures"] = figure_names();
  j["total_seconds"] = r.total_seconds;
  json rows = json::array();
  for (const Row& row : r.rows) {
    const ErrorFigures& e = row.err;
    json passes = json::object();
    for (const PassTime& p : breakdown(row)) passes[p.name] = p.seconds;
    rows.push_back({{"variant", row.variant},
                    {"method", row.method},
                    {"param", row.param},
                    {"value", row.value},
                    {"budget", row.budget},
                    {"seconds", row.seconds},
                    {"seconds_min", row.seconds_min},
                    {"seconds_max", row.seconds_max},
                    {"spp", row.spp},
                    {"mse", e.mse},
                    {"rmse", std::sqrt(std::max(0.0, e.mse))},
                    {"rel_mse", e.rel_mse},
                    {"bias2", e.bias2},
                    {"bias2_stderr", e.bias2_stderr},
                    {"bias2_z", std::isfinite(e.bias2_z) ? json(e.bias2_z) : json(nullptr)},
                    {"bias2_p", e.bias2_p},
                    {"variance", e.variance},
                    {"variance_stderr", e.variance_stderr},
                    {"rel_bias2", e.rel_bias2},
                    {"rel_variance", e.rel_variance},
                    {"residual", e.residual},
                    {"reference_noise", e.reference_noise},
                    {"mean", e.mean},
                    {"reference_mean", e.reference_mean},
                    {"efficiency", row.efficiency},
                    {"pareto", row.pareto},
                    {"pass_seconds", passes}});
  }
  j["rows"] = rows;
  json slopes = json::array();
  const auto finite_or_null = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  for (const Slope& sl : time_slopes(r))
    slopes.push_back({{"variant", sl.variant},
                      {"mse_vs_seconds", finite_or_null(sl.mse)},
                      {"bias2_vs_seconds", finite_or_null(sl.bias2)},
                      {"budgets", sl.budgets}});
  j["loglog_slopes"] = slopes;
  return j;
}

namespace {

const char* kStyle =
    "body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse}"
    "td,th{border:1px solid #ccc;padding:3px 6px;text-align:right;font-size:12px}"
    "th{background:#f4f4f4}img{image-rendering:pixelated;width:160px}figure{margin:1em 0}"
    ".ramp{display:inline-block;width:240px;height:12px;vertical-align:middle;"
    "background:linear-gradient(to right,#440154,#3b528b,#21918c,#5ec962,#fde725)}";

std::string html_head(const StudySpec& sp) {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
         escape(sp.title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
}

/// The title, what was rendered how, the reference and how the figures are estimated.
std::string html_intro(const StudyResult& r) {
  const StudySpec& sp = r.spec;
  std::ostringstream h;
  h << "<h1>" << escape(sp.title.empty() ? "caustic study" : sp.title) << "</h1>\n<p>Scene <code>"
    << escape(sp.scene) << "</code>, " << r.width << "&times;" << r.height << " pixels, "
    << (sp.budget_kind == BudgetKind::Seconds ? "equal time" : "equal samples") << " budgets ("
    << budget_unit(r) << "):";
  for (double b : sp.budgets) h << " " << num(b);
  h << "; " << sp.repeats << " repeats per method and budget (repeat r: seed " << sp.seed
    << " + r); " << traversal_name(sp.traversal) << " ray traversal. Study time "
    << num(r.total_seconds) << " s.</p>\n<p>Reference: " << escape(r.reference_info.description)
    << ". Its own noise (mean variance of its pixels): " << num(r.reference_info.noise) << " "
    << kRadiance2 << " (RMSE " << num(std::sqrt(r.reference_info.noise)) << " W m^-2 sr^-1)"
    << (r.reference_info.noise_known ? ", subtracted from MSE and bias&sup2;" : ", unknown")
    << ".</p>\n"
    << "<p>Estimators (docs/study.md): MSE is measured from each repeat's squared error; "
       "bias&sup2; from the mean of the repeats, less the mean's own noise (variance / R) and "
       "the reference's; variance is the unbiased (R&minus;1) variance across repeats. MSE "
       "&minus; (bias&sup2; + variance) is printed as the residual: it is a check, not an "
       "assumption. Radiance is in W m^-2 sr^-1, squared errors in "
    << kRadiance2 << ".</p>\n";
  return h.str();
}

/// MSE and efficiency against time, one series per variant.
std::string html_time_figures(const StudyResult& r, const std::vector<std::string>& variants) {
  std::vector<svg::Series> err, eff;
  for (const std::string& v : variants) {
    svg::Series a{v, {}, {}, {}}, b{v, {}, {}, {}};
    for (const Row& row : r.rows)
      if (row.variant == v) {
        a.x.push_back(row.seconds), a.y.push_back(row.err.mse), a.mark.push_back(row.pareto);
        b.x.push_back(row.seconds), b.y.push_back(row.efficiency), b.mark.push_back(row.pareto);
      }
    err.push_back(a);
    eff.push_back(b);
  }
  std::ostringstream h;
  h << "<h2>Error versus time</h2>\n<figure id=\"error-vs-time\">\n"
    << svg::loglog("MSE versus time per render", "seconds per render (wall time)",
                   std::string("MSE ") + kRadiance2, err)
    << "<figcaption>Each point is one budget (mean over the repeats); filled points are on the "
       "Pareto front (no other configuration is both faster and more accurate). Points with "
       "MSE &le; 0 (pure noise) cannot be drawn on log axes.</figcaption></figure>\n";
  h << "<p>Log-log slope of MSE (and bias&sup2;) against seconds per render, least squares over "
       "the budgets:";
  for (const Slope& sl : time_slopes(r))
    h << " " << escape(sl.variant) << " " << num(sl.mse, 3) << " (" << num(sl.bias2, 3) << ");";
  h << "</p>\n";
  h << "<figure id=\"efficiency-vs-time\">\n"
    << svg::loglog("Efficiency 1 / (MSE x time)", "seconds per render (wall time)",
                   std::string("efficiency 1/(") + kRadiance2 + " s)", eff)
    << "<figcaption>Higher is better; a consistent but biased method's efficiency falls once "
       "bias dominates.</figcaption></figure>\n";
  return h.str();
}

/// Bias² and variance as shares of each row's MSE, grouped by variant.
std::string html_bias_variance(const StudyResult& r, const std::vector<std::string>& variants) {
  std::vector<svg::BarGroup> groups;
  for (const std::string& v : variants) {
    svg::BarGroup g{v, {}};
    for (const Row& row : r.rows)
      if (row.variant == v)
        g.bars.push_back({num(row.budget) + " " + budget_unit(r),
                          "MSE " + num(row.err.mse, 2),
                          {row.err.bias2, row.err.variance}});
    groups.push_back(g);
  }
  std::ostringstream h;
  h << "<h2>Bias&sup2; and variance</h2>\n<figure id=\"bias-variance\">\n"
    << svg::share_bars("Bias² and variance, shares of the MSE, per budget", {"bias²", "variance"},
                       groups)
    << "<figcaption>Each bar is one budget; its MSE is written above it. A negative bias&sup2; "
       "estimate (noise around 0) is drawn as 0; the table gives each bias&sup2; with its "
       "standard error.</figcaption></figure>\n";
  return h.str();
}

/// Seconds per pass of each variant at the largest budget.
std::string html_pass_times(const StudyResult& r) {
  const auto names = pass_names(r);
  std::vector<svg::Bar> bars;
  const double top = *std::max_element(r.spec.budgets.begin(), r.spec.budgets.end());
  for (const Row& row : r.rows)
    if (row.budget == top) {
      svg::Bar b{row.variant, "", {}};
      for (const std::string& n : names) b.parts.push_back(pass_seconds(row, n));
      bars.push_back(b);
    }
  std::ostringstream h;
  h << "<h2>Time per pass</h2>\n<figure id=\"pass-times\">\n"
    << svg::horizontal_bars(
           "Seconds per pass at the largest budget (" + num(top) + " " + budget_unit(r) + ")",
           "seconds (mean over the repeats)", names, bars)
    << "<figcaption>From each render's stats (pass_seconds); '" << kRest
    << "' is the wall time of the call not inside a named pass (for path and light: the image "
       "pass).</figcaption></figure>\n";
  return h.str();
}

/// Every row's figures.
std::string html_table(const StudyResult& r) {
  std::ostringstream h;
  h << "<h2>Figures</h2>\n<table>\n<tr><th>variant</th><th>budget (" << budget_unit(r)
    << ")</th><th>seconds</th><th>spp</th><th>MSE</th><th>bias&sup2; &plusmn; s.e.</th>"
       "<th>z</th><th>variance</th><th>bias&sup2; + variance</th><th>residual</th>"
       "<th>rel. MSE</th><th>efficiency</th><th>Pareto</th></tr>\n";
  for (const Row& row : r.rows) {
    const ErrorFigures& e = row.err;
    h << "<tr><td style=\"text-align:left\">" << escape(row.variant) << "</td><td>"
      << num(row.budget) << "</td><td>" << num(row.seconds) << " s</td><td>" << num(row.spp)
      << "</td><td>" << num(e.mse) << "</td><td>" << num(e.bias2) << " &plusmn; "
      << num(e.bias2_stderr, 2) << "</td><td>" << num(e.bias2_z, 2) << "</td><td>"
      << num(e.variance) << "</td><td>" << num(e.bias2 + e.variance) << "</td><td>"
      << num(e.residual, 2) << "</td><td>" << num(e.rel_mse) << "</td><td>" << num(row.efficiency)
      << "</td><td>" << (row.pareto ? "yes" : "") << "</td></tr>\n";
  }
  h << "</table>\n<p>MSE, bias&sup2;, variance and residual in " << kRadiance2
    << "; efficiency in 1/(" << kRadiance2
    << " s); z = bias&sup2; / its standard error (one-sided test of bias&sup2; = 0).</p>\n";
  return h.str();
}

/// A table of the rows' pictures (images/PREFIX-i.png), a variant per line, a budget per column.
std::string html_image_table(const StudyResult& r, const std::vector<std::string>& variants,
                             const std::string& prefix) {
  std::ostringstream h;
  h << "<table>\n<tr><th>variant</th>";
  for (double b : r.spec.budgets) h << "<th>" << num(b) << " " << budget_unit(r) << "</th>";
  h << "</tr>\n";
  for (const std::string& v : variants) {
    h << "<tr><td style=\"text-align:left\">" << escape(v) << "</td>";
    for (size_t i = 0; i < r.rows.size(); ++i)
      if (r.rows[i].variant == v)
        h << "<td><img src=\"images/" << prefix << "-" << i << ".png\" alt=\"" << escape(v)
          << "\"></td>";
    h << "</tr>\n";
  }
  h << "</table>\n";
  return h.str();
}

/// Repeat 0's images, and the per-pixel error maps with their colour scale.
std::string html_images(const StudyResult& r, const std::vector<std::string>& variants) {
  std::ostringstream h;
  h << "<h2>Images (repeat 0)</h2>\n<p>Exposure &times;" << num(exposure_of(r))
    << " (the reference's mean at 0.5), sRGB. Reference: <img src=\"images/reference.png\" "
       "alt=\"reference\"></p>\n";
  h << html_image_table(r, variants, "image");
  const ErrorScale es = error_scale(r);
  h << "<h2>Per-pixel error</h2>\n<p>False colour of each pixel's MSE (channels averaged, same "
       "estimator as the table), log scale: "
    << num(es.lo, 2) << " <span class=\"ramp\"></span> " << num(es.hi, 2) << " " << kRadiance2
    << "; darkest also for MSE &le; " << num(es.lo, 2) << ".</p>\n";
  h << html_image_table(r, variants, "error");
  return h.str();
}

}  // namespace

std::string to_html(const StudyResult& r) {
  const auto variants = variant_order(r);
  return html_head(r.spec) + html_intro(r) + html_time_figures(r, variants) +
         html_bias_variance(r, variants) + html_pass_times(r) + html_table(r) +
         html_images(r, variants) + "</body>\n</html>\n";
}

void write_report(const std::string& dir, const StudyResult& r) {
  fs::path d(dir);
  std::error_code ec;
  fs::create_directories(d / "images", ec);
  if (ec) throw std::runtime_error(dir + ": cannot create the output folder: " + ec.message());
  const double exposure = exposure_of(r);
  write_png((d / "images/reference.png").string(), to_image(r.reference_image, exposure));
  const ErrorScale es = error_scale(r);
  for (size_t i = 0; i < r.rows.size(); ++i) {
    write_png((d / ("images/image-" + std::to_string(i) + ".png")).string(),
              to_image(r.rows[i].first_image, exposure));
    write_png((d / ("images/error-" + std::to_string(i) + ".png")).string(),
              error_image(r.rows[i], r.width, r.height, es));
  }
  write_text_atomic((d / "study.csv").string(), to_csv(r));
  write_text_atomic((d / "study.json").string(), to_json(r).dump(2) + "\n");
  write_text_atomic((d / "report.html").string(), to_html(r));
}

std::string summary_table(const StudyResult& r) {
  std::ostringstream s;
  char line[512];
  std::snprintf(line, sizeof line, "%-30s %10s %9s %11s %11s %9s %11s %10s %11s\n", "variant",
                ("budget/" + budget_unit(r)).c_str(), "time/s", "MSE", "bias2", "z(bias2)",
                "variance", "residual", "efficiency");
  s << line;
  for (const Row& row : r.rows) {
    const ErrorFigures& e = row.err;
    std::snprintf(line, sizeof line,
                  "%-30s %10.4g %9.3g %11.4g %11.4g %9.3g %11.4g %10.2g %11.4g%s\n",
                  row.variant.c_str(), row.budget, row.seconds, e.mse, e.bias2, e.bias2_z,
                  e.variance, e.residual, row.efficiency, row.pareto ? "  pareto" : "");
    s << line;
  }
  s << "MSE, bias2, variance, residual in " << kRadiance2 << "; efficiency in 1/(" << kRadiance2
    << " s)\n";
  s << "log-log slope against seconds per render (least squares over the budgets):\n";
  for (const Slope& sl : time_slopes(r)) {
    std::snprintf(line, sizeof line, "  %-30s MSE %7.3f   bias2 %7.3f   (%d budgets)\n",
                  sl.variant.c_str(), sl.mse, sl.bias2, sl.budgets);
    s << line;
  }
  return s.str();
}

}  // namespace caustic::study
